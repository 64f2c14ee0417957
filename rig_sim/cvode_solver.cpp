#include "rig_sim/cvode_solver.hpp"

#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "rig_sim/sundials_kernels.hpp"

namespace rigloop::rig_sim {
namespace {

[[noreturn, gnu::noinline]] void Fail(int flag, const char* function, const std::string& detail) {
  std::string message = std::string(function) + " failed: " + CVodeGetReturnFlagName(flag);
  if (!detail.empty()) message += " (" + detail + ")";
  throw std::runtime_error(message);
}

// The one place a SUNDIALS return flag is checked. `detail` carries CVODE's own message when the
// error handler captured one. The test inline, the message out of line (AdvanceTo checks two
// flags per controller tick).
inline void Check(int flag, const char* function, const std::string& detail = {}) {
  if (flag < 0) [[unlikely]] Fail(flag, function, detail);
}

template <typename T>
T* CheckHandle(T* handle, const char* function) {
  if (handle == nullptr) throw std::runtime_error(std::string(function) + " returned null");
  return handle;
}

struct ContextDeleter {
  void operator()(_SUNContext* context) const {
    SUNContext ctx = context;
    SUNContext_Free(&ctx);
  }
};
struct VectorDeleter {
  void operator()(_generic_N_Vector* v) const { N_VDestroy(v); }
};
struct MatrixDeleter {
  void operator()(_generic_SUNMatrix* m) const { SUNMatDestroy(m); }
};
struct LinearSolverDeleter {
  void operator()(_generic_SUNLinearSolver* s) const { SUNLinSolFree(s); }
};
struct NonlinearSolverDeleter {
  void operator()(_generic_SUNNonlinearSolver* s) const { SUNNonlinSolFree(s); }
};
struct CvodeMemDeleter {
  void operator()(void* mem) const { CVodeFree(&mem); }
};

}  // namespace

struct CvodeSolver::Impl {
  OdeSystem* system = nullptr;
  int n = 0;
  // Declaration order is destruction order reversed: cvode_mem goes first, the context last.
  std::unique_ptr<_SUNContext, ContextDeleter> context;
  std::unique_ptr<_generic_N_Vector, VectorDeleter> y;
  std::unique_ptr<_generic_N_Vector, VectorDeleter> abstol;
  std::unique_ptr<_generic_SUNMatrix, MatrixDeleter> matrix;
  std::unique_ptr<_generic_SUNLinearSolver, LinearSolverDeleter> linear_solver;
  std::unique_ptr<_generic_SUNNonlinearSolver, NonlinearSolverDeleter> nonlinear_solver;
  std::unique_ptr<void, CvodeMemDeleter> mem;
  double initial_step = 0.0;
  double relative_tolerance = 0.0;
  double t = 0.0;
  std::string last_error;
  std::exception_ptr callback_exception;
  CvodeStats done;  // counters of the runs before the last restart

  static int RhsTrampoline(realtype t, N_Vector y, N_Vector ydot, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      // Every vector here is a serial one (made by N_VNew_Serial or cloned from one).
      return self->system->Rhs(t, NV_DATA_S(y), NV_DATA_S(ydot)) ? 0 : 1;
    } catch (...) {
      self->callback_exception = std::current_exception();
      return -1;
    }
  }

  static int JacTrampoline(realtype t, N_Vector y, N_Vector /*fy*/, SUNMatrix jac, void* user_data,
                           N_Vector, N_Vector, N_Vector) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      double* data = SUNDenseMatrix_Data(jac);
      std::fill(data, data + static_cast<std::ptrdiff_t>(self->n) * self->n, 0.0);
      return self->system->Jacobian(t, NV_DATA_S(y), data) ? 0 : 1;
    } catch (...) {
      self->callback_exception = std::current_exception();
      return -1;
    }
  }

  // The error weights w_i = 1 / (rtol |y_i| + atol_i), computed as CVODE's own weights for
  // CVodeSVtolerances (|y|, then rtol |y| + 1 atol, then the reciprocal: the same operations, so
  // the same weights bit for bit), without its four vector operations through the library.
  // The absolute tolerances are > 0 (checked in the constructor), so CVODE's test for a
  // denominator <= 0 cannot fail (a NaN state gives NaN weights in both) and is left out.
  static int ErrorWeights(N_Vector y, N_Vector ewt, void* user_data) {
    const auto* self = static_cast<const Impl*>(user_data);
    const double* yd = NV_DATA_S(y);
    const double* atol = NV_DATA_S(self->abstol.get());
    double* w = NV_DATA_S(ewt);
    const double rtol = self->relative_tolerance;
    const auto weigh = [&](int i) { w[i] = 1.0 / (rtol * std::abs(yd[i]) + atol[i]); };
    if (self->n == 5) {  // the MSP25's hydraulics: a loop of known length
      for (int i = 0; i < 5; ++i) weigh(i);
    } else {
      for (int i = 0; i < self->n; ++i) weigh(i);
    }
    return 0;
  }

  static void ErrorHandler(int /*error_code*/, const char* /*module*/, const char* function,
                           char* msg, void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    self->last_error = std::string(function) + ": " + msg;
  }

  void Accumulate() {
    long steps = 0, rhs = 0, setups = 0, fails = 0, jacs = 0, iters = 0;
    Check(CVodeGetNumSteps(mem.get(), &steps), "CVodeGetNumSteps");
    Check(CVodeGetNumRhsEvals(mem.get(), &rhs), "CVodeGetNumRhsEvals");
    Check(CVodeGetNumErrTestFails(mem.get(), &fails), "CVodeGetNumErrTestFails");
    Check(CVodeGetNumLinSolvSetups(mem.get(), &setups), "CVodeGetNumLinSolvSetups");
    Check(CVodeGetNumJacEvals(mem.get(), &jacs), "CVodeGetNumJacEvals");
    Check(CVodeGetNumNonlinSolvIters(mem.get(), &iters), "CVodeGetNumNonlinSolvIters");
    done.linear_solver_setups += setups;
    done.steps += steps;
    done.rhs_evaluations += rhs;
    done.error_test_failures += fails;
    done.jacobian_evaluations += jacs;
    done.nonlinear_iterations += iters;
  }
};

CvodeSolver::CvodeSolver(OdeSystem& system, const CvodeOptions& options)
    : impl_(std::make_unique<Impl>()) {
  const int n = system.size();
  if (n <= 0) throw std::invalid_argument("CvodeSolver: the system has no states");
  if (options.absolute_tolerance.size() != n) {
    throw std::invalid_argument("CvodeSolver: absolute_tolerance has " +
                                std::to_string(options.absolute_tolerance.size()) +
                                " entries, the system " + std::to_string(n) + " states");
  }
  if (!(options.relative_tolerance > 0) || !(options.absolute_tolerance.array() > 0).all()) {
    throw std::invalid_argument("CvodeSolver: tolerances must be > 0");
  }
  if (options.max_order < 1 || options.max_order > 5) {
    throw std::invalid_argument("CvodeSolver: max_order must be 1..5");
  }
  Impl& s = *impl_;
  s.system = &system;
  s.n = n;
  s.initial_step = options.initial_step;
  s.relative_tolerance = options.relative_tolerance;

  SUNContext ctx = nullptr;
  Check(SUNContext_Create(nullptr, &ctx), "SUNContext_Create");
  s.context.reset(ctx);
  // The library's serial vector, dense matrix and dense solver with their arithmetic compiled
  // here (sundials_kernels.hpp: the same operations in the same order, bit for bit); CVODE's
  // work vectors are clones of y and inherit it.
  s.y.reset(CheckHandle(N_VNew_Serial(n, ctx), "N_VNew_Serial"));
  sundials_kernels::InstallVectorOps(s.y.get());
  N_VConst(0.0, s.y.get());
  s.abstol.reset(CheckHandle(N_VNew_Serial(n, ctx), "N_VNew_Serial"));
  sundials_kernels::InstallVectorOps(s.abstol.get());
  std::memcpy(N_VGetArrayPointer(s.abstol.get()), options.absolute_tolerance.data(),
              sizeof(double) * static_cast<std::size_t>(n));
  s.matrix.reset(CheckHandle(SUNDenseMatrix(n, n, ctx), "SUNDenseMatrix"));
  sundials_kernels::InstallDenseMatrixOps(s.matrix.get());
  s.linear_solver.reset(
      CheckHandle(SUNLinSol_Dense(s.y.get(), s.matrix.get(), ctx), "SUNLinSol_Dense"));
  sundials_kernels::InstallDenseSolverOps(s.linear_solver.get());
  s.mem.reset(CheckHandle(CVodeCreate(CV_BDF, ctx), "CVodeCreate"));
  void* mem = s.mem.get();
  Check(CVodeSetErrHandlerFn(mem, &Impl::ErrorHandler, &s), "CVodeSetErrHandlerFn");
  Check(CVodeInit(mem, &Impl::RhsTrampoline, 0.0, s.y.get()), "CVodeInit");
  Check(CVodeSetUserData(mem, &s), "CVodeSetUserData");
  Check(CVodeWFtolerances(mem, &Impl::ErrorWeights), "CVodeWFtolerances");
  // CVODE's Newton iteration, with its vector operations compiled here (sundials_kernels.hpp);
  // CVODE does not own it: freed after cvode_mem.
  s.nonlinear_solver.reset(
      CheckHandle(sundials_kernels::NewNewtonSolver(s.y.get()), "NewNewtonSolver"));
  Check(CVodeSetNonlinearSolver(mem, s.nonlinear_solver.get()), "CVodeSetNonlinearSolver");
  Check(CVodeSetLinearSolver(mem, s.linear_solver.get(), s.matrix.get()), "CVodeSetLinearSolver");
  Check(CVodeSetJacFn(mem, &Impl::JacTrampoline), "CVodeSetJacFn");
  Check(CVodeSetMaxNumSteps(mem, options.max_steps), "CVodeSetMaxNumSteps");
  Check(CVodeSetMaxOrd(mem, options.max_order), "CVodeSetMaxOrd");
  if (options.max_step > 0) Check(CVodeSetMaxStep(mem, options.max_step), "CVodeSetMaxStep");
  if (options.max_gamma_change > 0) {
    Check(CVodeSetDeltaGammaMaxLSetup(mem, options.max_gamma_change),
          "CVodeSetDeltaGammaMaxLSetup");
  }
  if (options.initial_step > 0) {
    Check(CVodeSetInitStep(mem, options.initial_step), "CVodeSetInitStep");
  }
}

CvodeSolver::~CvodeSolver() = default;

void CvodeSolver::Restart(double t0, const Eigen::Ref<const Eigen::VectorXd>& y0) {
  Impl& s = *impl_;
  if (y0.size() != s.n) throw std::invalid_argument("CvodeSolver::Restart: wrong state size");
  s.Accumulate();
  ++s.done.restarts;
  double* y = N_VGetArrayPointer(s.y.get());
  if (y0.data() != y) std::memcpy(y, y0.data(), sizeof(double) * static_cast<std::size_t>(s.n));
  Check(CVodeReInit(s.mem.get(), t0, s.y.get()), "CVodeReInit", s.last_error);
  s.t = t0;
}

Eigen::Map<const Eigen::VectorXd> CvodeSolver::AdvanceTo(double t_stop) {
  Impl& s = *impl_;
  void* mem = s.mem.get();
  Check(CVodeSetStopTime(mem, t_stop), "CVodeSetStopTime", s.last_error);
  double t_reached = s.t;
  if (s.callback_exception) s.callback_exception = nullptr;
  const int flag = CVode(mem, t_stop, s.y.get(), &t_reached, CV_NORMAL);
  if (s.callback_exception) std::rethrow_exception(s.callback_exception);
  Check(flag, "CVode", s.last_error);
  s.t = t_reached;
  return state();
}

Eigen::Map<const Eigen::VectorXd> CvodeSolver::state() const {
  return Eigen::Map<const Eigen::VectorXd>(NV_DATA_S(impl_->y.get()), impl_->n);  // serial
}

Eigen::VectorXd CvodeSolver::WeightedLocalErrors() const {
  Impl& s = *impl_;
  std::unique_ptr<_generic_N_Vector, VectorDeleter> errors(
      CheckHandle(N_VNew_Serial(s.n, s.context.get()), "N_VNew_Serial"));
  std::unique_ptr<_generic_N_Vector, VectorDeleter> weights(
      CheckHandle(N_VNew_Serial(s.n, s.context.get()), "N_VNew_Serial"));
  Check(CVodeGetEstLocalErrors(s.mem.get(), errors.get()), "CVodeGetEstLocalErrors");
  Check(CVodeGetErrWeights(s.mem.get(), weights.get()), "CVodeGetErrWeights");
  N_VProd(errors.get(), weights.get(), errors.get());
  N_VAbs(errors.get(), errors.get());
  return Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(errors.get()), s.n);
}

double CvodeSolver::time() const { return impl_->t; }

CvodeStats CvodeSolver::stats() const {
  // Counters of the current run are added to those of the runs before it.
  Impl& s = *impl_;
  const CvodeStats before = s.done;
  s.Accumulate();
  CvodeStats total = s.done;
  s.done = before;
  return total;
}

}  // namespace rigloop::rig_sim
