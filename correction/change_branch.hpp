// A nonlinear branch of the measured response fitted on the change between two replays (the pair
// (u_k - u_b, y_k - y_b) of "The estimate"), and the correction that makes it follow the
// reference (docs/correction.md, "The second step from a branch fitted on the change"). SI
// units: m, m/s, s.
//
// The model of a replay (u, y), an equation error on the inverse's grid (G the identified model,
// Q the inverse's low-pass):
//   y = G u + N(y) + d,  N(y) = sum_i sum_{m=-B..A} theta_{i,m} phi_i(n - m),
//   phi = ( y_Q, v, tanh(v / v_1), tanh(v / v_2), max(v, 0), |v| v / (1 m/s),
//           max(v - k_1, 0), max(-v - k_1, 0), max(v - k_2, 0), max(-v - k_2, 0) ),
//   y_Q = Q y, v = d(y_Q)/dt (zero phase, on the grid: V = j w Q Y),
// forces of the response's velocity as they displace the closed-loop rig: friction's smooth sign
// at two knees, a damping that differs between the two directions (max(v, 0)) and whose slope
// changes at two knee velocities in each direction (a digressive damper's), an orifice's |v| v,
// and linear terms; each through a FIR of B taps before and A after (the force-to-displacement
// response), 10 (A + B + 1) parameters theta. The knees are generic, not the simulated rig's
// parameters (docs/rig_model.md: a Stribeck velocity of 10 mm/s, the damper's knee at 0.1 m/s):
// with those in their place the second correction was worse (docs/correction.md). d is what the model
// does not hold; it is taken to be the same in both replays of a pair.
//
// Fit (ChangeBranch::FitPair): least squares on the change only, theta minimising
//   || (d_k - d_b) - (Phi(y_k) - Phi(y_b)) theta ||^2 + ridge theta^T diag(A) theta
// over the evaluation window, d = y - G u, A the change regressors' normal matrix. Fitted on the
// replays themselves (y_b = G u_b + N(y_b)) the same branch explains the replay and not the next
// step (docs/correction.md); fitted on the change it is a model of the step's response, odd and
// even in the step.
//
// The correction (ChangeBranch::Error): with y = r wanted, the model about the best replay b,
// r - y_b = G (u - u_b) + N(r) - N(y_b), so the step is L T[(r - y_b) - (N(r) - N(y_b))]:
// explicit, since N is evaluated at the reference, not at a predicted response (the loop
// y = G u + N(y) need not be simulated).
#pragma once

#include <string>

#include <Eigen/Core>

#include "correction/error_metrics.hpp"
#include "correction/inverse.hpp"
#include "correction/trajectory_learning.hpp"

namespace rigloop::correction {

struct ChangeBranchOptions {
  // When the corrections after the first come from the branch: never, when the reference's
  // content drifts along the record (learning.origin_drift_limit, as learning.origin: a sweep),
  // when it stays put (a road), or always.
  LearningOrigin use = LearningOrigin::kNone;
  int taps_before = 4;            // B; [0, 64]
  int taps_after = 64;            // A; [0, 256]
  double velocity_1_m_s = 0.002;  // v_1 of the first smooth sign; > 0
  double velocity_2_m_s = 0.02;   // v_2 of the second; > 0
  double knee_1_m_s = 0.05;       // k_1 of the first hinges; > 0
  double knee_2_m_s = 0.2;        // k_2 of the second; > 0
  double ridge = 0.03;            // relative to diag(A); [0, 1)
  double step_gain = 1.0;         // gamma of a correction from the branch is gain x this; (0, 1]
  // The first this many corrections after the first (the first with a pair to fit) come from the
  // branch, the later ones from the learning; 0: every one. [0, 100].
  int corrections = 1;
  // True when the options are consistent; else names the field in *error ("change.taps_after").
  bool Validate(std::string* error) const;
};

class ChangeBranch {
 public:
  static constexpr int kRegressors = 10;
  // 10 (taps_before + taps_after + 1).
  static Eigen::Index Parameters(const ChangeBranchOptions& options);
  // N(y) = Phi(y) theta on the inverse's grid. @pre y has the record's length and theta
  // Parameters(options) values.
  static Eigen::VectorXd Branch(const FrequencyDomainInverse& inverse,
                                const ChangeBranchOptions& options,
                                const Eigen::Ref<const Eigen::VectorXd>& theta,
                                const Eigen::Ref<const Eigen::VectorXd>& y);
  // theta from the pair (u_k, y_k) against (u_b, y_b) over `window` (the fit above).
  // @throws std::invalid_argument if a record has the wrong length or is not finite, or the
  //         window lies outside the record.
  static Eigen::VectorXd FitPair(const FrequencyDomainInverse& inverse,
                                 const ChangeBranchOptions& options, const EvaluationWindow& window,
                                 const Eigen::Ref<const Eigen::VectorXd>& u_k,
                                 const Eigen::Ref<const Eigen::VectorXd>& y_k,
                                 const Eigen::Ref<const Eigen::VectorXd>& u_b,
                                 const Eigen::Ref<const Eigen::VectorXd>& y_b);
  // The error the next step is computed from: (r - y_b) - (N(r) - N(y_b)) (before the taper).
  // @pre r, y_b have the record's length; theta Parameters(options) values.
  static Eigen::VectorXd Error(const FrequencyDomainInverse& inverse,
                               const ChangeBranchOptions& options,
                               const Eigen::Ref<const Eigen::VectorXd>& theta,
                               const Eigen::Ref<const Eigen::VectorXd>& r,
                               const Eigen::Ref<const Eigen::VectorXd>& y_b);
};

}  // namespace rigloop::correction
