// A small C++ owner of one CVODE integrator (BDF, Newton iteration, dense direct linear solver
// with a user Jacobian) for the plants of rig_sim. Every SUNDIALS handle (context, N_Vector,
// SUNMatrix, SUNLinearSolver, cvode_mem) has an RAII owner, and every return flag is checked
// through one helper that throws std::runtime_error naming the SUNDIALS function.
// SUNDIALS stays out of this header (pimpl) so that rig_sim's users never see it.
#pragma once

#include <memory>

#include <Eigen/Core>

namespace rigloop::rig_sim {

// An ODE dy/dt = f(t, y) of fixed size with its Jacobian J = df/dy.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int size() const = 0;
  // Writes f(t, y) to ydot. Returns false when f cannot be evaluated at (t, y) (CVODE then
  // retries with a smaller step). Must not throw.
  virtual bool Rhs(double t, const double* y, double* ydot) = 0;
  // Writes J(t, y) column-major (size() x size(), leading dimension size()) to jac, which holds
  // zeros on entry. Returns false on failure. Must not throw.
  virtual bool Jacobian(double t, const double* y, double* jac) = 0;
};

struct CvodeOptions {
  double relative_tolerance = 1e-6;
  Eigen::VectorXd absolute_tolerance;  // one per state, all > 0
  double max_step = 0.0;               // 0: unbounded
  double initial_step = 0.0;           // 0: CVODE estimates it after every restart
  long max_steps = 20000;              // per AdvanceTo call
  int max_order = 5;                   // BDF order 1..5
  // Largest relative change of γ = h l_0 before the Newton matrix I - γ J is refactored
  // (CVodeSetDeltaGammaMaxLSetup); 0 keeps CVODE's default 0.3.
  double max_gamma_change = 0.0;
};

struct CvodeStats {
  long steps = 0;
  long rhs_evaluations = 0;
  long jacobian_evaluations = 0;
  long linear_solver_setups = 0;
  long error_test_failures = 0;
  long nonlinear_iterations = 0;
  long restarts = 0;
};

class CvodeSolver {
 public:
  // Creates the integrator for `system` (which must outlive the solver) at t = 0, y = 0.
  // @throws std::invalid_argument for bad options (tolerance size or sign, max_order);
  //         std::runtime_error if a SUNDIALS call fails.
  CvodeSolver(OdeSystem& system, const CvodeOptions& options);
  ~CvodeSolver();
  CvodeSolver(const CvodeSolver&) = delete;
  CvodeSolver& operator=(const CvodeSolver&) = delete;

  // Restarts the integration at (t0, y0) with CVodeReInit: BDF order 1, history discarded. Call
  // it after every discontinuity of f (a jump of a held input).
  // @pre y0.size() == system.size().
  void Restart(double t0, const Eigen::Ref<const Eigen::VectorXd>& y0);
  // Integrates from the current time to exactly t_stop (CVodeSetStopTime) and returns the state
  // there; the view stays valid until the next call.
  // @throws std::runtime_error if CVODE fails (too many steps, error test or convergence
  //         failures), with CVODE's flag name and message.
  Eigen::Map<const Eigen::VectorXd> AdvanceTo(double t_stop);
  // The current state (after Restart: y0; after AdvanceTo: y(t_stop)).
  Eigen::Map<const Eigen::VectorXd> state() const;
  double time() const;
  // Cumulative counters since construction, summed over restarts.
  CvodeStats stats() const;
  // The last step's estimated local errors times the error weights (|e_i| w_i; a step passes
  // when their RMS is <= 1): which states limit the step size.
  Eigen::VectorXd WeightedLocalErrors() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rigloop::rig_sim
