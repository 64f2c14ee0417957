// Fatigue equivalence of a response and its reference: do they do the same damage to the
// specimen? Rainflow counting per ASTM E1049-85 (section 5.4.4, the three-point method with the
// residue counted as half cycles), Basquin pseudo-damage and level crossings. Pure functions of
// a sampled signal in any unit (the ranges are in the signal's unit; m in rigloop).
//   cycle i: range S_i = |peak - valley|, mean (peak + valley) / 2, count n_i in {1, 1/2}
//   pseudo-damage D(m) = sum_i n_i S_i^m   (Basquin S-N curve N S^m = const, Miner's sum, the
//                                            constant dropped: only ratios are meaningful)
//   ratio(m) = D_response(m) / D_reference(m): 1 = equal damage; a response a x r gives |a|^m.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace rigloop::correction {

struct RainflowCycle {
  double range = 0.0;  // |peak - valley|
  double mean = 0.0;   // (peak + valley) / 2
  double count = 0.0;  // 1 for a closed cycle, 0.5 for a half cycle (start point or residue)
};

// The turning points of x: its first and last samples and every strict reversal between them
// (a plateau counts once). @throws std::invalid_argument if x holds NaN or inf.
std::vector<double> TurningPoints(const Eigen::Ref<const Eigen::VectorXd>& x);

// ASTM E1049-85 5.4.4 rainflow counting of x, in the order the cycles are counted; the ranges
// left at the end (the residue) are half cycles. O(n).
// @throws std::invalid_argument if x holds NaN or inf.
std::vector<RainflowCycle> RainflowCount(const Eigen::Ref<const Eigen::VectorXd>& x);

// D(m) = sum n_i S_i^m. @throws std::invalid_argument unless m > 0 and finite.
double PseudoDamage(const std::vector<RainflowCycle>& cycles, double basquin_slope);

// D_response(m) / D_reference(m) on the rainflow cycles of both signals.
// @throws std::invalid_argument if a signal holds NaN/inf, m is not > 0, or the reference has no
//         range at all (D_reference = 0: nothing to compare with).
double PseudoDamageRatio(const Eigen::Ref<const Eigen::VectorXd>& response,
                         const Eigen::Ref<const Eigen::VectorXd>& reference, double basquin_slope);

// Level-crossing counts (ASTM E1049-85 5.1): for each level, the number of times x crosses it
// upwards (x_{i-1} < level <= x_i). @throws std::invalid_argument if x holds NaN or inf.
Eigen::VectorXd UpCrossings(const Eigen::Ref<const Eigen::VectorXd>& x,
                            const Eigen::Ref<const Eigen::VectorXd>& levels);

// The comparison a campaign reports: ratios for the Basquin slopes 3, 5 and 10 (welded steel,
// typical component, ductile cast/forged), the cycle counts of both signals and their largest
// ranges.
struct FatigueComparison {
  static constexpr double kSlopes[3] = {3.0, 5.0, 10.0};
  double damage_ratio[3] = {0.0, 0.0, 0.0};  // response / reference, one per kSlopes
  double reference_cycles = 0.0;             // sum n_i
  double response_cycles = 0.0;
  double reference_max_range = 0.0;
  double response_max_range = 0.0;
};
// @throws as PseudoDamageRatio.
FatigueComparison CompareFatigue(const Eigen::Ref<const Eigen::VectorXd>& response,
                                 const Eigen::Ref<const Eigen::VectorXd>& reference);

}  // namespace rigloop::correction
