// rig_sim/sundials_kernels against the SUNDIALS library's own serial N_Vector, dense SUNMatrix
// and dense SUNLinearSolver: the same inputs through both must give the same bits (the kernels
// promise the same operations in the same order), on seeded random data, every special case of
// N_VLinearSum and the aliasing CVODE uses (z = x, z = y); the fused and vector-array operations
// against the library's fallback for unset ones; the Newton solver against SUNNonlinSol_Newton
// in a whole CVODE integration.
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "rig_sim/sundials_kernels.hpp"
#include "tests/support/sundials_vectors.hpp"

namespace rigloop::rig_sim {
namespace {

using rigloop::testing::SameBits;
using rigloop::testing::Vector;

// A library vector and a kernel vector holding the same values.
struct Pair {
  Vector lib, fast;
};

Pair MakePair(SUNContext ctx, const std::vector<double>& values) {
  const auto n = static_cast<sunindextype>(values.size());
  Pair p{Vector(N_VNew_Serial(n, ctx)), Vector(N_VNew_Serial(n, ctx))};
  sundials_kernels::InstallVectorOps(p.fast.get());
  std::memcpy(N_VGetArrayPointer(p.lib.get()), values.data(), sizeof(double) * values.size());
  std::memcpy(N_VGetArrayPointer(p.fast.get()), values.data(), sizeof(double) * values.size());
  return p;
}

std::vector<double> Random(std::mt19937& rng, int n, double scale) {
  std::normal_distribution<double> g(0.0, scale);
  std::vector<double> v(static_cast<std::size_t>(n));
  for (double& x : v) x = g(rng);
  return v;
}

class SundialsKernels : public ::testing::Test {
 protected:
  rigloop::testing::SundialsContext context_;
  SUNContext ctx() const { return context_.ctx; }
};

TEST_F(SundialsKernels, LinearSumMatchesTheLibraryInEveryCaseAndAliasing) {
  std::mt19937 rng(17);
  const double c = 0.3711, d = -2.25e-3;
  const double cases[][2] = {{1, 1},  {1, -1}, {-1, 1}, {-1, -1}, {1, c}, {c, 1}, {-1, c},
                             {c, -1}, {c, c},  {c, -c}, {c, d},   {0, c}, {c, 0}, {d, 1e5}};
  for (int n : {1, 5, 7, 16, 30}) {
    for (const auto& ab : cases) {
      for (int alias = 0; alias < 3; ++alias) {  // z distinct, z = x, z = y
        Pair x = MakePair(ctx(), Random(rng, n, 1e3));
        Pair y = MakePair(ctx(), Random(rng, n, 1e-2));
        Pair z = MakePair(ctx(), std::vector<double>(static_cast<std::size_t>(n), 0.0));
        N_Vector zl = alias == 0 ? z.lib.get() : alias == 1 ? x.lib.get() : y.lib.get();
        N_Vector zf = alias == 0 ? z.fast.get() : alias == 1 ? x.fast.get() : y.fast.get();
        N_VLinearSum(ab[0], x.lib.get(), ab[1], y.lib.get(), zl);
        N_VLinearSum(ab[0], x.fast.get(), ab[1], y.fast.get(), zf);
        EXPECT_TRUE(SameBits(zl, zf))
            << "n " << n << ", a " << ab[0] << ", b " << ab[1] << ", alias " << alias;
      }
    }
  }
}

TEST_F(SundialsKernels, ElementwiseOpsAndNormsMatchTheLibrary) {
  std::mt19937 rng(18);
  for (int n : {1, 5, 7, 30}) {
    std::vector<double> xv = Random(rng, n, 10.0), wv = Random(rng, n, 1e4);
    xv[0] = 0.0;  // InvTest and MinQuotient's skipped zero
    Pair x = MakePair(ctx(), xv), w = MakePair(ctx(), wv);
    Pair id = MakePair(ctx(), Random(rng, n, 1.0));
    Pair cm = MakePair(ctx(), std::vector<double>(static_cast<std::size_t>(n), 2.0));
    Pair z = MakePair(ctx(), std::vector<double>(static_cast<std::size_t>(n), 0.0));
    auto check = [&](const char* what) {
      EXPECT_TRUE(SameBits(z.lib.get(), z.fast.get())) << what;
    };
    for (double s : {1.0, -1.0, 0.731}) {
      N_VScale(s, x.lib.get(), z.lib.get());
      N_VScale(s, x.fast.get(), z.fast.get());
      check("scale");
    }
    N_VConst(3.5, z.lib.get());
    N_VConst(3.5, z.fast.get());
    check("const");
    N_VProd(x.lib.get(), w.lib.get(), z.lib.get());
    N_VProd(x.fast.get(), w.fast.get(), z.fast.get());
    check("prod");
    N_VDiv(w.lib.get(), x.lib.get(), z.lib.get());
    N_VDiv(w.fast.get(), x.fast.get(), z.fast.get());
    check("div");
    N_VAbs(x.lib.get(), z.lib.get());
    N_VAbs(x.fast.get(), z.fast.get());
    check("abs");
    N_VInv(w.lib.get(), z.lib.get());
    N_VInv(w.fast.get(), z.fast.get());
    check("inv");
    N_VAddConst(x.lib.get(), -0.25, z.lib.get());
    N_VAddConst(x.fast.get(), -0.25, z.fast.get());
    check("addconst");
    N_VCompare(5.0, x.lib.get(), z.lib.get());
    N_VCompare(5.0, x.fast.get(), z.fast.get());
    check("compare");
    EXPECT_EQ(N_VInvTest(x.lib.get(), z.lib.get()), N_VInvTest(x.fast.get(), z.fast.get()));
    check("invtest");
    EXPECT_EQ(N_VConstrMask(cm.lib.get(), x.lib.get(), z.lib.get()),
              N_VConstrMask(cm.fast.get(), x.fast.get(), z.fast.get()));
    check("constrmask");
    EXPECT_TRUE(
        SameBits(N_VWrmsNorm(x.lib.get(), w.lib.get()), N_VWrmsNorm(x.fast.get(), w.fast.get())));
    EXPECT_TRUE(SameBits(N_VWrmsNormMask(x.lib.get(), w.lib.get(), id.lib.get()),
                         N_VWrmsNormMask(x.fast.get(), w.fast.get(), id.fast.get())));
    EXPECT_TRUE(
        SameBits(N_VWL2Norm(x.lib.get(), w.lib.get()), N_VWL2Norm(x.fast.get(), w.fast.get())));
    EXPECT_TRUE(
        SameBits(N_VDotProd(x.lib.get(), w.lib.get()), N_VDotProd(x.fast.get(), w.fast.get())));
    EXPECT_TRUE(SameBits(N_VMaxNorm(x.lib.get()), N_VMaxNorm(x.fast.get())));
    EXPECT_TRUE(SameBits(N_VMin(x.lib.get()), N_VMin(x.fast.get())));
    EXPECT_TRUE(SameBits(N_VL1Norm(x.lib.get()), N_VL1Norm(x.fast.get())));
    EXPECT_TRUE(SameBits(N_VMinQuotient(w.lib.get(), x.lib.get()),
                         N_VMinQuotient(w.fast.get(), x.fast.get())));
  }
}

struct MatrixDeleter {
  void operator()(_generic_SUNMatrix* m) const { SUNMatDestroy(m); }
};
struct SolverDeleter {
  void operator()(_generic_SUNLinearSolver* s) const { SUNLinSolFree(s); }
};
using Matrix = std::unique_ptr<_generic_SUNMatrix, MatrixDeleter>;
using Solver = std::unique_ptr<_generic_SUNLinearSolver, SolverDeleter>;

// I - γ J for a random J (what CVODE factors), through the library's dense matrix and solver and
// through the kernels: the same copy, I + cA, LU, pivots and solution, bit for bit.
TEST_F(SundialsKernels, DenseMatrixAndSolverMatchTheLibrary) {
  std::mt19937 rng(19);
  for (int n : {1, 5, 7, 12, 30}) {
    const std::vector<double> jv = Random(rng, n * n, 1e3);
    Pair b = MakePair(ctx(), Random(rng, n, 1.0));
    Pair x = MakePair(ctx(), std::vector<double>(static_cast<std::size_t>(n), 0.0));
    Matrix j_lib(SUNDenseMatrix(n, n, ctx())), a_lib(SUNDenseMatrix(n, n, ctx()));
    Matrix j_fast(SUNDenseMatrix(n, n, ctx())), a_fast(SUNDenseMatrix(n, n, ctx()));
    sundials_kernels::InstallDenseMatrixOps(j_fast.get());
    sundials_kernels::InstallDenseMatrixOps(a_fast.get());
    std::memcpy(SUNDenseMatrix_Data(j_lib.get()), jv.data(), sizeof(double) * jv.size());
    std::memcpy(SUNDenseMatrix_Data(j_fast.get()), jv.data(), sizeof(double) * jv.size());
    ASSERT_EQ(SUNMatCopy(j_lib.get(), a_lib.get()), SUNMAT_SUCCESS);
    ASSERT_EQ(SUNMatCopy(j_fast.get(), a_fast.get()), SUNMAT_SUCCESS);
    ASSERT_EQ(SUNMatScaleAddI(-2.7e-5, a_lib.get()), SUNMAT_SUCCESS);
    ASSERT_EQ(SUNMatScaleAddI(-2.7e-5, a_fast.get()), SUNMAT_SUCCESS);
    const std::size_t bytes = sizeof(double) * jv.size();
    EXPECT_EQ(
        std::memcmp(SUNDenseMatrix_Data(a_lib.get()), SUNDenseMatrix_Data(a_fast.get()), bytes), 0)
        << "I + cA, n " << n;
    // A clone (CVODE's saved Jacobian) keeps the kernels.
    Matrix clone(SUNMatClone(a_fast.get()));
    EXPECT_EQ(clone->ops->copy, a_fast->ops->copy);

    Solver s_lib(SUNLinSol_Dense(b.lib.get(), a_lib.get(), ctx()));
    Solver s_fast(SUNLinSol_Dense(b.fast.get(), a_fast.get(), ctx()));
    sundials_kernels::InstallDenseSolverOps(s_fast.get());
    ASSERT_EQ(SUNLinSolSetup(s_lib.get(), a_lib.get()), SUNLS_SUCCESS);
    ASSERT_EQ(SUNLinSolSetup(s_fast.get(), a_fast.get()), SUNLS_SUCCESS);
    EXPECT_EQ(
        std::memcmp(SUNDenseMatrix_Data(a_lib.get()), SUNDenseMatrix_Data(a_fast.get()), bytes), 0)
        << "LU, n " << n;
    const auto pivots = [](SUNLinearSolver s) {
      return static_cast<SUNLinearSolverContent_Dense>(s->content)->pivots;
    };
    EXPECT_EQ(std::memcmp(pivots(s_lib.get()), pivots(s_fast.get()),
                          sizeof(sunindextype) * static_cast<std::size_t>(n)),
              0)
        << "pivots, n " << n;
    ASSERT_EQ(SUNLinSolSolve(s_lib.get(), a_lib.get(), x.lib.get(), b.lib.get(), 0.0),
              SUNLS_SUCCESS);
    ASSERT_EQ(SUNLinSolSolve(s_fast.get(), a_fast.get(), x.fast.get(), b.fast.get(), 0.0),
              SUNLS_SUCCESS);
    EXPECT_TRUE(SameBits(x.lib.get(), x.fast.get())) << "solution, n " << n;
  }
}

TEST_F(SundialsKernels, ASingularMatrixFailsAsTheLibrarysDoes) {
  const int n = 5;
  Pair b = MakePair(ctx(), std::vector<double>(n, 1.0));
  Matrix a_lib(SUNDenseMatrix(n, n, ctx())), a_fast(SUNDenseMatrix(n, n, ctx()));
  sundials_kernels::InstallDenseMatrixOps(a_fast.get());
  // Column 2 all zero: the third pivot is zero.
  for (SUNMatrix a : {a_lib.get(), a_fast.get()}) {
    double* d = SUNDenseMatrix_Data(a);
    for (int k = 0; k < n * n; ++k) d[k] = (k / n == 2) ? 0.0 : 1.0 + k % 7 + (k % n == k / n);
  }
  Solver s_lib(SUNLinSol_Dense(b.lib.get(), a_lib.get(), ctx()));
  Solver s_fast(SUNLinSol_Dense(b.fast.get(), a_fast.get(), ctx()));
  sundials_kernels::InstallDenseSolverOps(s_fast.get());
  const int lib_flag = SUNLinSolSetup(s_lib.get(), a_lib.get());
  EXPECT_EQ(lib_flag, SUNLS_LUFACT_FAIL);
  EXPECT_EQ(SUNLinSolSetup(s_fast.get(), a_fast.get()), lib_flag);
  EXPECT_EQ(SUNLinSolLastFlag(s_fast.get()), SUNLinSolLastFlag(s_lib.get()));
}

// The library vectors have no fused operations, so N_VLinearCombination & co. run SUNDIALS'
// generic fallback (N_VScale, N_VLinearSum per vector) on them: the kernels' fused operations
// must give those bits, with the aliasing CVODE uses (z = X_0, Z = Y in place).
TEST_F(SundialsKernels, FusedAndVectorArrayOpsMatchTheLibrarysFallback) {
  std::mt19937 rng(23);
  std::uniform_int_distribution<int> pick(0, 3);
  const auto coefficient = [&rng, &pick] {
    const int k = pick(rng);  // ±1 take N_VLinearSum's special cases
    return k == 0 ? 1.0 : k == 1 ? -1.0 : std::normal_distribution<double>(0.0, 2.0)(rng);
  };
  for (int n : {1, 5, 7, 16, 30}) {
    for (int nvec : {1, 2, 3, 6}) {
      for (int alias = 0; alias < 2; ++alias) {
        std::vector<Pair> x, y, z;
        std::vector<double> c(static_cast<std::size_t>(nvec));
        for (int i = 0; i < nvec; ++i) {
          x.push_back(MakePair(ctx(), Random(rng, n, 1e2)));
          y.push_back(MakePair(ctx(), Random(rng, n, 1e-3)));
          z.push_back(MakePair(ctx(), Random(rng, n, 1.0)));
          c[static_cast<std::size_t>(i)] = coefficient();
        }
        const auto lib = [](std::vector<Pair>& v) {
          std::vector<N_Vector> out;
          for (Pair& p : v) out.push_back(p.lib.get());
          return out;
        };
        const auto fast = [](std::vector<Pair>& v) {
          std::vector<N_Vector> out;
          for (Pair& p : v) out.push_back(p.fast.get());
          return out;
        };
        std::vector<N_Vector> xl = lib(x), xf = fast(x), yl = lib(y), yf = fast(y);
        std::vector<N_Vector> zl = alias ? yl : lib(z), zf = alias ? yf : fast(z);
        // z = sum c_i X_i, into a distinct z or into X_0.
        N_Vector lc_l = alias ? xl[0] : z[0].lib.get(), lc_f = alias ? xf[0] : z[0].fast.get();
        ASSERT_EQ(N_VLinearCombination(nvec, c.data(), xl.data(), lc_l), 0);
        ASSERT_EQ(N_VLinearCombination(nvec, c.data(), xf.data(), lc_f), 0);
        EXPECT_TRUE(SameBits(lc_l, lc_f)) << "LinearCombination n " << n << " nvec " << nvec;
        // Z_i = c_i x + Y_i (in place: Z = Y, as CVODE updates its history).
        // x is also Y_0 here: with c_0 = -1 that is x - x, +0 (not -0) in both.
        ASSERT_EQ(N_VScaleAddMulti(nvec, c.data(), y[0].lib.get(), yl.data(), zl.data()), 0);
        ASSERT_EQ(N_VScaleAddMulti(nvec, c.data(), y[0].fast.get(), yf.data(), zf.data()), 0);
        ASSERT_EQ(N_VScaleVectorArray(nvec, c.data(), xl.data(), zl.data()), 0);
        ASSERT_EQ(N_VScaleVectorArray(nvec, c.data(), xf.data(), zf.data()), 0);
        // Z_i = c_0 X_i - Y_i; where Y_i = c_0 X_i and c_0 = -1 it is the library's -y - x = +0.
        ASSERT_EQ(N_VLinearSumVectorArray(nvec, c[0], xl.data(), -1.0, yl.data(), zl.data()), 0);
        ASSERT_EQ(N_VLinearSumVectorArray(nvec, c[0], xf.data(), -1.0, yf.data(), zf.data()), 0);
        std::vector<double> dl(static_cast<std::size_t>(nvec)), df(dl.size());
        ASSERT_EQ(N_VDotProdMulti(nvec, x[0].lib.get(), yl.data(), dl.data()), 0);
        ASSERT_EQ(N_VDotProdMulti(nvec, x[0].fast.get(), yf.data(), df.data()), 0);
        std::vector<double> nl(dl.size()), nf(dl.size());
        ASSERT_EQ(N_VWrmsNormVectorArray(nvec, xl.data(), yl.data(), nl.data()), 0);
        ASSERT_EQ(N_VWrmsNormVectorArray(nvec, xf.data(), yf.data(), nf.data()), 0);
        for (int i = 0; i < nvec; ++i) {
          const auto k = static_cast<std::size_t>(i);
          EXPECT_TRUE(SameBits(zl[k], zf[k])) << "vector arrays n " << n << " vector " << i;
          EXPECT_TRUE(SameBits(yl[k], yf[k])) << "ScaleAddMulti n " << n << " vector " << i;
          EXPECT_TRUE(SameBits(dl[k], df[k])) << "DotProdMulti n " << n << " vector " << i;
          EXPECT_TRUE(SameBits(nl[k], nf[k])) << "WrmsNormVectorArray n " << n << " vector " << i;
        }
      }
    }
  }
}

// Van der Pol at mu = 1000 as a first-order system: stiff, with the Newton iteration's
// convergence failures and retries along the relaxation oscillation.
int VanDerPol(realtype, N_Vector y, N_Vector ydot, void*) {
  const double* u = NV_DATA_S(y);
  double* du = NV_DATA_S(ydot);
  du[0] = u[1];
  du[1] = 1000.0 * (1.0 - u[0] * u[0]) * u[1] - u[0];
  return 0;
}

struct CvodeRun {
  std::vector<double> states;  // y at every output time
  long steps = 0, rhs = 0, iterations = 0, conv_fails = 0, error_fails = 0, setups = 0;
};

// One CVODE integration to t = 1, 2, ..., 3000 with the kernels' vectors; with `own_newton` the
// kernels' Newton solver, else the library's default SUNNonlinSol_Newton.
CvodeRun Integrate(SUNContext ctx, bool own_newton) {
  Vector y(N_VNew_Serial(2, ctx));
  sundials_kernels::InstallVectorOps(y.get());
  NV_Ith_S(y.get(), 0) = 2.0;
  NV_Ith_S(y.get(), 1) = 0.0;
  Matrix a(SUNDenseMatrix(2, 2, ctx));
  Solver ls(SUNLinSol_Dense(y.get(), a.get(), ctx));
  void* mem = CVodeCreate(CV_BDF, ctx);
  EXPECT_EQ(CVodeInit(mem, VanDerPol, 0.0, y.get()), CV_SUCCESS);
  EXPECT_EQ(CVodeSStolerances(mem, 1e-6, 1e-8), CV_SUCCESS);
  EXPECT_EQ(CVodeSetLinearSolver(mem, ls.get(), a.get()), CV_SUCCESS);
  EXPECT_EQ(CVodeSetMaxNumSteps(mem, 100000), CV_SUCCESS);
  SUNNonlinearSolver nls = own_newton ? sundials_kernels::NewNewtonSolver(y.get()) : nullptr;
  if (own_newton) {
    EXPECT_EQ(CVodeSetNonlinearSolver(mem, nls), CV_SUCCESS);
  }
  CvodeRun run;
  for (int k = 1; k <= 3000; ++k) {
    double t = 0.0;
    if (CVode(mem, static_cast<double>(k), y.get(), &t, CV_NORMAL) < 0) {
      ADD_FAILURE() << "CVode failed at t " << k;
      break;
    }
    run.states.push_back(NV_Ith_S(y.get(), 0));
    run.states.push_back(NV_Ith_S(y.get(), 1));
  }
  CVodeGetNumSteps(mem, &run.steps);
  CVodeGetNumRhsEvals(mem, &run.rhs);
  CVodeGetNumNonlinSolvIters(mem, &run.iterations);
  CVodeGetNumNonlinSolvConvFails(mem, &run.conv_fails);
  CVodeGetNumErrTestFails(mem, &run.error_fails);
  CVodeGetNumLinSolvSetups(mem, &run.setups);
  CVodeFree(&mem);
  if (nls != nullptr) SUNNonlinSolFree(nls);
  return run;
}

TEST_F(SundialsKernels, NewtonSolverTakesTheLibrarysSteps) {
  const CvodeRun lib = Integrate(ctx(), false);
  const CvodeRun own = Integrate(ctx(), true);
  ASSERT_EQ(lib.states.size(), own.states.size());
  EXPECT_EQ(std::memcmp(lib.states.data(), own.states.data(), sizeof(double) * lib.states.size()),
            0);
  EXPECT_EQ(own.steps, lib.steps);
  EXPECT_EQ(own.rhs, lib.rhs);
  EXPECT_EQ(own.iterations, lib.iterations);
  EXPECT_EQ(own.conv_fails, lib.conv_fails);
  EXPECT_EQ(own.error_fails, lib.error_fails);
  EXPECT_EQ(own.setups, lib.setups);
  EXPECT_GT(lib.conv_fails, 0);  // the retry path was taken
}

}  // namespace
}  // namespace rigloop::rig_sim
