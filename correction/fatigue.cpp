#include "correction/fatigue.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rigloop::correction {
namespace {

void RequireFinite(const Eigen::Ref<const Eigen::VectorXd>& x, const char* what) {
  if (!x.allFinite()) throw std::invalid_argument(std::string(what) + ": the signal holds NaN or inf");
}

void RequireSlope(double m) {
  if (!(std::isfinite(m) && m > 0)) {
    throw std::invalid_argument("pseudo-damage: the Basquin slope must be > 0, not " + std::to_string(m));
  }
}

RainflowCycle Cycle(double a, double b, double count) {
  return {std::abs(a - b), 0.5 * (a + b), count};
}

}  // namespace

std::vector<double> TurningPoints(const Eigen::Ref<const Eigen::VectorXd>& x) {
  RequireFinite(x, "turning points");
  std::vector<double> points;
  if (x.size() == 0) return points;
  points.push_back(x[0]);
  int direction = 0;  // +1 rising, -1 falling, 0 not yet known
  for (Eigen::Index i = 1; i < x.size(); ++i) {
    const double step = x[i] - points.back();
    if (step == 0.0) continue;
    const int d = step > 0 ? 1 : -1;
    if (direction == 0 || d == direction) {
      // Still going the same way: the last point moves on (the first sample stays).
      if (direction == 0) {
        points.push_back(x[i]);
      } else {
        points.back() = x[i];
      }
    } else {
      points.push_back(x[i]);
    }
    direction = d;
  }
  return points;
}

std::vector<RainflowCycle> RainflowCount(const Eigen::Ref<const Eigen::VectorXd>& x) {
  RequireFinite(x, "rainflow");
  const std::vector<double> points = TurningPoints(x);
  std::vector<RainflowCycle> cycles;
  // The points read but not yet discarded; stack[start] is the standard's point S while it is
  // still on the stack (it is always the bottom one: only its range can be a half cycle).
  std::vector<double> stack;
  stack.reserve(points.size());
  for (const double point : points) {
    stack.push_back(point);
    while (stack.size() >= 3) {
      const std::size_t n = stack.size();
      const double x_range = std::abs(stack[n - 1] - stack[n - 2]);
      const double y_range = std::abs(stack[n - 2] - stack[n - 3]);
      if (x_range < y_range) break;
      if (n == 3) {
        // Y holds the starting point: a half cycle; S moves to Y's second point.
        cycles.push_back(Cycle(stack[0], stack[1], 0.5));
        stack.erase(stack.begin());
      } else {
        cycles.push_back(Cycle(stack[n - 3], stack[n - 2], 1.0));
        stack.erase(stack.end() - 3, stack.end() - 1);
      }
    }
  }
  for (std::size_t i = 1; i < stack.size(); ++i) cycles.push_back(Cycle(stack[i - 1], stack[i], 0.5));
  return cycles;
}

double PseudoDamage(const std::vector<RainflowCycle>& cycles, double basquin_slope) {
  RequireSlope(basquin_slope);
  double damage = 0.0;
  for (const RainflowCycle& c : cycles) damage += c.count * std::pow(c.range, basquin_slope);
  return damage;
}

double PseudoDamageRatio(const Eigen::Ref<const Eigen::VectorXd>& response,
                         const Eigen::Ref<const Eigen::VectorXd>& reference, double basquin_slope) {
  RequireSlope(basquin_slope);
  const double d_reference = PseudoDamage(RainflowCount(reference), basquin_slope);
  if (!(d_reference > 0)) {
    throw std::invalid_argument("pseudo-damage ratio: the reference has no cycles (constant signal)");
  }
  return PseudoDamage(RainflowCount(response), basquin_slope) / d_reference;
}

Eigen::VectorXd UpCrossings(const Eigen::Ref<const Eigen::VectorXd>& x,
                            const Eigen::Ref<const Eigen::VectorXd>& levels) {
  RequireFinite(x, "level crossings");
  Eigen::VectorXd counts = Eigen::VectorXd::Zero(levels.size());
  // Sorted levels: each rising step adds one to the levels in (x_{i-1}, x_i].
  std::vector<std::pair<double, Eigen::Index>> sorted;
  for (Eigen::Index j = 0; j < levels.size(); ++j) sorted.emplace_back(levels[j], j);
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> keys;
  for (const auto& s : sorted) keys.push_back(s.first);
  std::vector<double> diff(sorted.size() + 1, 0.0);  // difference array over sorted levels
  for (Eigen::Index i = 1; i < x.size(); ++i) {
    if (!(x[i] > x[i - 1])) continue;
    const auto lo = std::upper_bound(keys.begin(), keys.end(), x[i - 1]) - keys.begin();
    const auto hi = std::upper_bound(keys.begin(), keys.end(), x[i]) - keys.begin();
    diff[static_cast<std::size_t>(lo)] += 1.0;
    diff[static_cast<std::size_t>(hi)] -= 1.0;
  }
  double running = 0.0;
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    running += diff[k];
    counts[sorted[k].second] = running;
  }
  return counts;
}

FatigueComparison CompareFatigue(const Eigen::Ref<const Eigen::VectorXd>& response,
                                 const Eigen::Ref<const Eigen::VectorXd>& reference) {
  const std::vector<RainflowCycle> c_ref = RainflowCount(reference);
  const std::vector<RainflowCycle> c_res = RainflowCount(response);
  FatigueComparison out;
  for (int k = 0; k < 3; ++k) {
    const double d_ref = PseudoDamage(c_ref, FatigueComparison::kSlopes[k]);
    if (!(d_ref > 0)) {
      throw std::invalid_argument("fatigue comparison: the reference has no cycles (constant signal)");
    }
    out.damage_ratio[k] = PseudoDamage(c_res, FatigueComparison::kSlopes[k]) / d_ref;
  }
  for (const auto& c : c_ref) {
    out.reference_cycles += c.count;
    out.reference_max_range = std::max(out.reference_max_range, c.range);
  }
  for (const auto& c : c_res) {
    out.response_cycles += c.count;
    out.response_max_range = std::max(out.response_max_range, c.range);
  }
  return out;
}

}  // namespace rigloop::correction
