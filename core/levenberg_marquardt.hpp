// Levenberg-Marquardt minimisation of a criterion F(x) through its Gauss-Newton model: the one
// minimiser behind the polynomial PEM, the state-space PEM and the Hammerstein-Wiener
// estimators. Options, summary and termination reasons follow Ceres' Solver::Options and
// Solver::Summary; a numerical outcome is a summary, never an exception.
//
// Problem. The caller supplies F(x) and, at accepted points, a Gauss-Newton model in step
// coordinates delta (d of them; x itself may have more entries):
//   F(x [+] delta) ~ F(x) + s (2 g' delta + delta' H delta),  H = J' W J (d x d),  g = J' W r,
// J the Jacobian of the residuals r with respect to delta, W a fixed weighting and s a scale:
//   F = r' r                          W = I, s = 1     (polynomial PEM: sum eps^2)
//   F = (1/N) r' r                    W = I, s = 1/N   (Hammerstein-Wiener: mean square)
//   F = log det((1/N) sum e e')       W = Lambda^-1 at x, s = 1/N  (state-space PEM; the first
//                                     derivative is exact, H is the Gauss-Newton one)
// x [+] delta is Plus(x, delta), x + delta unless the problem projects or moves in local
// coordinates (roots reflected into the unit disc, the state space modulo similarity).
//
// Step. (H + mu D) delta = -g with Marquardt's scaling
//   D = diag(max(H_ii, min_relative_diagonal * max_j H_jj, 1e-300)),
// so that the step does not depend on the units of the parameters. The trial x+ = x [+] delta is
// accepted when F(x+) is finite and below F(x); otherwise it is rejected, mu raised and the same
// H, g solved again.
//
// Damping (mu starts at initial_damping):
//   kGainRatio (Nielsen 1999; Madsen, Nielsen and Tingleff 2004, sec. 3.2): with the gain ratio
//     rho = (F(x) - F(x+)) / (-s (2 g' delta + delta' H delta)) (0 if the denominator is <= 0),
//     accepted: mu <- max(mu max(1/3, 1 - (2 rho - 1)^3), min_damping), nu <- 2;
//     rejected: mu <- mu nu, nu <- 2 nu (nu starts at 2).
//   kFixedFactor (Marquardt 1963): accepted: mu <- max(mu / damping_factor, min_damping);
//     rejected: mu <- mu damping_factor.
//
// Stop tests (scale(F) = max(|F|, min_cost_scale); a tolerance of 0 switches its test off):
//   gradient  after each linearisation, the Gauss-Newton decrement (what the full Gauss-Newton
//             step predicts it would gain) s g' (H + 1e-14 max_i D_ii I)^-1 g
//             <= gradient_tolerance scale(F)                                   kGradientTolerance
//   function  after an accepted step, (F(x) - F(x+)) / scale(F) < function_tolerance on
//             function_tolerance_repeats accepted steps in a row               kFunctionTolerance
//   step      after an accepted step, |x+ - x| <= step_tolerance (|x+| + step_tolerance) while
//             F(x) - F(x+) <= step_max_decrease scale(F) (a short step alone may only mean
//             heavy damping)                                                   kStepTolerance
//   progress  mu > max_damping after a rejection, or max_consecutive_rejections rejections in
//             a row                                                            kNoProgress
//   budget    max_iterations iterations (iteration_unit says what one is)     kMaxIterations
// With check_rank_at_solution, H at the returned x whose numerical rank (complete orthogonal
// decomposition, Eigen's threshold) is below d turns any of these into kIllConditioned. A
// non-finite H or g ends kIllConditioned at once; a start where F cannot be evaluated ends
// kInvalidStart.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "core/estimation_result.hpp"

namespace rigloop::core {

// H, g and s of the Gauss-Newton model above.
struct GaussNewtonModel {
  Eigen::MatrixXd jtj;  // H = J' W J, d x d, symmetric positive semi-definite
  Eigen::VectorXd jtr;  // g = J' W r, d
  double scale = 1.0;   // s
};

// What the minimiser asks of a problem. Call order: Evaluate(x0), Accept(x0) if that succeeded;
// then per step Plus(x, delta) and Evaluate at its result, and Accept when the step is taken.
// Linearize(x) and Plus(x, .) are only called at the current point x, the last one accepted, and
// Linearize before any other point has been evaluated, so a problem may reuse what Evaluate(x)
// computed (residuals, filter states) for the Jacobian.
class LevenbergMarquardtProblem {
 public:
  virtual ~LevenbergMarquardtProblem() = default;
  // F(x) into *cost. False when x lies outside the problem's domain (an unstable predictor or
  // filter): the step is rejected as one that raises F would be. A non-finite cost is rejected
  // too.
  virtual bool Evaluate(const Eigen::VectorXd& x, double* cost) = 0;
  // x, the point of the last Evaluate, becomes the current point.
  virtual void Accept(const Eigen::VectorXd& x) { static_cast<void>(x); }
  // The Gauss-Newton model at the current point x. d may change from one call to the next.
  virtual void Linearize(const Eigen::VectorXd& x, GaussNewtonModel* model) = 0;
  // The trial point for the step delta (d entries) from the current point x.
  virtual Eigen::VectorXd Plus(const Eigen::VectorXd& x, const Eigen::VectorXd& delta) {
    return x + delta;
  }
};

enum class DampingRule { kGainRatio, kFixedFactor };
std::string ToString(DampingRule rule);
// @throws std::invalid_argument unless text is "gain_ratio" or "fixed_factor".
DampingRule DampingRuleFromString(std::string_view text);

// What counts as one iteration against max_iterations. kTrialStep: every solve of the damped
// system, accepted or not (as Ceres and MINPACK count). kLinearization: one Gauss-Newton model
// with the damped solves from it up to the first accepted one (as levmar counts).
enum class IterationUnit { kTrialStep, kLinearization };
std::string ToString(IterationUnit unit);
// @throws std::invalid_argument unless text is "trial_step" or "linearization".
IterationUnit IterationUnitFromString(std::string_view text);

struct LevenbergMarquardtOptions {
  int max_iterations = 100;
  IterationUnit iteration_unit = IterationUnit::kTrialStep;

  DampingRule damping_rule = DampingRule::kGainRatio;
  double initial_damping = 1e-4;
  double damping_factor = 10.0;  // kFixedFactor only
  double min_damping = 0.0;      // floor after an accepted step
  double max_damping = 1e16;     // above this after a rejection: kNoProgress
  int max_consecutive_rejections = 1000000;
  double min_relative_diagonal = 0.0;  // floor of D relative to the largest H_ii

  double gradient_tolerance = 1e-10;
  double function_tolerance = 0.0;
  int function_tolerance_repeats = 1;
  double step_tolerance = 1e-10;
  double step_max_decrease = 1e-8;
  double min_cost_scale = 1e-300;  // F below this in magnitude counts as this in the tests

  bool check_rank_at_solution = false;

  // Adds a secant estimate S of the second-order term of the Hessian (for a sum of squares,
  // sum_i r_i d2 r_i / dx2, which J'J leaves out) to the model of every step: H = J'J + S.
  // Gauss-Newton alone converges only linearly when the residuals at the minimum are not
  // small; with S the steps become quasi-Newton ones. S starts at 0 and after each accepted
  // step s (x -> x + s) is sized and updated as in NL2SOL (Dennis, Gay and Welsch 1981):
  // y = g(x + s) - g(x), y# = y - J'J(x + s) s, S <- tau S with tau = min(1, |s'y#| / |s'S s|),
  // then the symmetric rank-two update that makes (J'J + S) s = y (skipped when y's <= 0).
  // A step whose damped H + mu D is not positive definite is taken from J'J alone. Only for
  // problems whose Plus is x + delta in fixed coordinates. The stopping tests, the gain ratio's
  // prediction aside (it uses H), and the J'J of the problem are those of Gauss-Newton.
  bool secant_second_order = false;
  // Read before every iteration (each Evaluate and Linearize): when set, the minimisation throws
  // EstimationStopped (estimation_result.hpp) instead of returning a summary, so that it unwinds
  // the starts and passes of the estimator it runs in. Null: never stopped.
  const StopFlag* stop = nullptr;

  // False with the first problem found in *error (when not null).
  bool IsValid(std::string* error) const;
  // @throws std::invalid_argument with the first problem found.
  void Validate() const;
};

enum class LevenbergMarquardtTermination {
  kFunctionTolerance,  // converged: F stopped decreasing
  kGradientTolerance,  // converged: the Gauss-Newton decrement is negligible
  kStepTolerance,      // converged: x stopped moving
  kMaxIterations,      // the iteration budget ran out; x is the best point found
  kNoProgress,         // no damped step lowers F any more (at a minimum, or stuck)
  kIllConditioned,     // H is rank deficient at x (or not finite): x is not locally unique
  kInvalidStart,       // F(x0) could not be evaluated; x is x0
};
std::string ToString(LevenbergMarquardtTermination termination);

struct LevenbergMarquardtSummary {
  LevenbergMarquardtTermination termination_type = LevenbergMarquardtTermination::kInvalidStart;
  // A tolerance test ended the iteration (kFunction/kGradient/kStepTolerance, or kIllConditioned
  // found by the rank test after one of them).
  bool converged = false;
  std::string message;  // why it stopped, with the numbers of the test that stopped it
  int iterations = 0;   // in options.iteration_unit
  int successful_steps = 0;
  int unsuccessful_steps = 0;
  double initial_cost = 0.0;  // F(x0)
  double final_cost = 0.0;    // F at the returned x; never above initial_cost
  double final_damping = 0.0;
  Eigen::Index rank = -1;       // numerical rank of H at x (check_rank_at_solution), else -1
  Eigen::Index parameters = 0;  // d of the last linearisation

  // "Levenberg-Marquardt: gradient_tolerance after 7 iterations (6 accepted, 1 rejected),
  // cost 12.5 -> 0.31: Gauss-Newton decrement 2.1e-13 <= 1e-10 of the cost".
  std::string BriefReport() const;
};

// kFunction/kGradient/kStepTolerance -> kConverged, kMaxIterations -> kMaxIterations,
// kIllConditioned -> kIllConditioned, kNoProgress and kInvalidStart -> kNoProgress.
EstimationStatus ToEstimationStatus(LevenbergMarquardtTermination termination);

// Minimises F from *x, which receives the best point found (the last accepted one).
// @throws std::invalid_argument if the options are invalid; EstimationStopped when
//         *options.stop is set.
LevenbergMarquardtSummary MinimizeLevenbergMarquardt(const LevenbergMarquardtOptions& options,
                                                     LevenbergMarquardtProblem& problem,
                                                     Eigen::VectorXd* x);

}  // namespace rigloop::core
