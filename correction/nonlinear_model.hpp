// A nonlinear model of the rig fitted to the replays, linear in its parameters, and the drive
// that makes the model follow the reference, found by iterating on the model before the rig plays
// anything (docs/correction.md, "Iterating on a nonlinear model"). SI units: m, m/s, s.
//
// The model, on the inverse's grid (G the identified LTI model, Q the inverse's low-pass), an
// LTI model plus a static-dynamic branch of the linear model's own response x = G u:
//   y = G u + N(u),
//   N(u) = sum_i sum_{m=-P..P} ( a_{i,m} phi_i(n - m) + c_{i,m} (G phi_i)(n - m) ),
//   phi = ( x_Q, v, tanh(v / v_1), tanh(v / v_2), |v| v / (1 m/s) ),
//   x_Q = Q G u, v = d(x_Q)/dt (zero phase, on the grid: V = j w Q G U),
// a friction-like branch of the response's velocity and its sign (the smooth tanh), an orifice
// term |v| v, and linear terms, each through a short two-sided FIR (the direct branch a) and
// through G and a short FIR (the branch that enters where the drive does, c). The record is
// taken as zero outside [0, N): a shifted regressor is zero where it leaves the record.
// P = taps; 2 x 5 x (2 P + 1) parameters theta. Why x = G u and not the measured response y:
// the same branch of y (y = G u + N(y), fitted with the measured y in the regressors) fitted
// iteration 0 of the sweep better (11.1 % -> 1.6 % of r) but predicted iteration 1's response
// worse than G alone (2.1 % against 2.0 % of r), and its substitutions diverged
// (docs/correction.md, "Iterating on a nonlinear model"); with x the model is explicit.
//
// Fit (NonlinearModel::Fit): least squares of the residual d = y - G u of every replay (u, y)
// on the regressors, over the evaluation window, from the normal equations kept as plain data
// (NonlinearSums: A = sum Phi^T Phi, b = sum Phi^T d), so a resumed session fits the same
// model; theta = (A + ridge diag(A))^-1 b.
//
// The drive (NonlinearModel::Drive): the model about the best replay (u_b, y_b), whose own
// residual the model keeps (d_b = y_b - G u_b - N(u_b) stays what it was),
//   yhat(u) = y_b + G (u - u_b) + N(u) - N(u_b),
// followed to r by fixed-point iterations with the regularised inverse L (inverse.hpp) as the
// preconditioner: u_0 = u_b,
//   u_{j+1} = u_j + L T(r - yhat(u_j)),
// T the cosine taper. The iterate whose predicted error |r - yhat_j| over the window is lowest is
// kept; the iterations stop early when the predicted error grows twice in a row. Where the model is
// linear (theta = 0) the first iterate is the plain correction u_b + L T(e_b).
#pragma once

#include <string>

#include <Eigen/Core>

#include "correction/error_metrics.hpp"
#include "correction/inverse.hpp"
#include "correction/trajectory_learning.hpp"

namespace rigloop::correction {

// Where the linear part G of the drive's model iterations (and their preconditioner L) comes
// from: the identified model's, or the response learned from the replays (trajectory_learning).
enum class NonlinearLinearPart { kModel, kLearned };
std::string ToString(NonlinearLinearPart part);  // "model", "learned"
// @throws std::invalid_argument naming the known values.
NonlinearLinearPart NonlinearLinearPartFromString(const std::string& name);

struct NonlinearModelOptions {
  // When the corrections come from the nonlinear model: never, when the reference's content
  // drifts along the record (learning.origin_drift_limit, as learning.origin), when it stays put
  // (steady: a road), or always.
  LearningOrigin use = LearningOrigin::kNone;
  int taps = 4;                  // P: 2 P + 1 taps per branch and regressor; [0, 32]
  double velocity_1_m_s = 0.002;  // v_1 of the first tanh; > 0
  double velocity_2_m_s = 0.02;   // v_2 of the second; > 0
  int iterations = 10;           // model iterations per correction; [1, 100]
  // gamma of a correction from the nonlinear model is gain x this; (0, 1].
  double step_gain = 1.0;
  double ridge = 0.03;  // relative to diag(A); [0, 1)
  NonlinearLinearPart linear = NonlinearLinearPart::kModel;
  // The first this many corrections come from the model, the later ones from the learning
  // (learning.mode); 0: every one. [0, 100].
  int corrections = 0;
  // True when the options are consistent; else names the field in *error ("nonlinear.taps").
  bool Validate(std::string* error) const;
};

// The normal equations of the fit, as plain data (persisted with the session state).
struct NonlinearSums {
  Eigen::MatrixXd gram;      // A, p x p (empty until the first replay)
  Eigen::VectorXd moment;    // b, p
  double residual_square = 0.0;  // sum of |d|^2 over the window
  int replays = 0;
  bool empty() const { return replays == 0; }
};

// The model iterations' outcome.
struct ModelDriveResult {
  Eigen::VectorXd drive_step;  // u_j - u_b of the kept iterate (before gamma and Q)
  int iterations = 0;          // the kept iterate's j
  double predicted_error_percent = 0.0;  // 100 |r - yhat_j| / |r| over the window
  double linear_error_percent = 0.0;     // the same for the first iterate (the plain correction)
};

class NonlinearModel {
 public:
  // The number of parameters for `taps`: 2 x 5 x (2 taps + 1).
  static Eigen::Index Parameters(int taps);
  // The regressors Phi(u) (N x Parameters) on the inverse's grid (G = inverse.model_response()).
  // @pre u has inverse.grid().record_length samples.
  static Eigen::MatrixXd Regressors(const FrequencyDomainInverse& inverse,
                                    const NonlinearModelOptions& options,
                                    const Eigen::Ref<const Eigen::VectorXd>& u);
  // Adds the replay (u, y) to `sums` over `window`.
  // @throws std::invalid_argument if u or y have the wrong length or are not finite, or the sums
  //         were made with another number of parameters.
  static void AddReplay(const FrequencyDomainInverse& inverse, const NonlinearModelOptions& options,
                        const EvaluationWindow& window, const Eigen::Ref<const Eigen::VectorXd>& u,
                        const Eigen::Ref<const Eigen::VectorXd>& y, NonlinearSums* sums);
  // theta from the sums. @throws std::invalid_argument if the sums are empty or of another size.
  static NonlinearModel Fit(const FrequencyDomainInverse& inverse,
                            const NonlinearModelOptions& options, const NonlinearSums& sums);
  // A model with the given parameters (tests, synthetic plants).
  // @throws std::invalid_argument if theta has not Parameters(options.taps) values.
  NonlinearModel(const FrequencyDomainInverse& inverse, const NonlinearModelOptions& options,
                 Eigen::VectorXd theta);

  // N(u). @pre u has the record's length.
  Eigen::VectorXd Branch(const Eigen::Ref<const Eigen::VectorXd>& u) const;
  // y = G u + N(u) (a synthetic plant of the model's form).
  Eigen::VectorXd Simulate(const Eigen::Ref<const Eigen::VectorXd>& u) const;
  // The model iterations above, from the best replay (u_b, y_b) towards r, with `linear` the
  // inverse whose G is the iterations' linear part and whose L their preconditioner (the
  // identified model's, or the learned response's: NonlinearModelOptions::linear).
  // @pre r, u_b, y_b have the record's length; taper_samples >= 0.
  ModelDriveResult Drive(const FrequencyDomainInverse& linear,
                         const Eigen::Ref<const Eigen::VectorXd>& r,
                         const Eigen::Ref<const Eigen::VectorXd>& u_b,
                         const Eigen::Ref<const Eigen::VectorXd>& y_b,
                         const EvaluationWindow& window, Eigen::Index taper_samples) const;

  const Eigen::VectorXd& theta() const { return theta_; }

 private:
  NonlinearModelOptions options_;
  Eigen::VectorXd theta_;
  Eigen::VectorXcd g_;    // G on the grid
  Eigen::VectorXcd dq_;   // j w Q on the grid, rad/s
  Eigen::VectorXcd q_;    // Q on the grid
  Eigen::Index record_length_ = 0;
  Eigen::Index fft_length_ = 0;
};

}  // namespace rigloop::correction
