#include "rig_sim/sundials_kernels.hpp"

#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cfloat>
#include <cmath>

namespace rigloop::rig_sim::sundials_kernels {
namespace {

// ---- serial N_Vector ----------------------------------------------------------------------

inline sunindextype Length(N_Vector v) { return NV_LENGTH_S(v); }
inline realtype* Data(N_Vector v) { return NV_DATA_S(v); }

// The loops below are written for a length fixed at compile time (the MSP25's hydraulics have
// 5 states, 7 with the frame: ForEachLength picks the instance) and for any length (N = 0).
// With N fixed the elements are read into registers before any is stored, so a result that is
// one of the operands (z == x, CVODE's in-place updates) needs no aliasing checks; each element
// only depends on the same element of the operands, so the order of the stores does not matter.
template <int N>
inline sunindextype Fixed(sunindextype n) {
  return N > 0 ? N : n;
}

// Calls body.template operator()<N>() with N = 5, 7 or 0 (any length).
template <typename Body>
inline auto ForEachLength(sunindextype n, Body&& body) {
  if (n == 5) return body.template operator()<5>();
  if (n == 7) return body.template operator()<7>();
  return body.template operator()<0>();
}

// z = a x + b y as the serial implementation computes it. Its special cases for a or b of ±1
// (x + y, y - x, a x + y, b y - x, ...) give the values of the plain formula bit for bit, signed
// zeros included (a product by ±1 and a negation are exact, u - v is u + (-v), a sum commutes);
// only a == b, computed as a (x + y), and a == -b, as a (x - y), round differently, and the
// library takes those two only when a is not ±1 (for a = b = -1 it computes -y - x, which is +0
// where -(x + y) would be -0).
enum class SumCase { kGeneral, kSum, kScaleSum, kScaleDiff };

inline SumCase CaseOf(realtype a, realtype b) {
  if (a == b) {
    if (a == 1.0) return SumCase::kSum;  // x + y, the general formula's value
    return a == -1.0 ? SumCase::kGeneral : SumCase::kScaleSum;
  }
  if (a == -b && a != 1.0 && a != -1.0) return SumCase::kScaleDiff;
  return SumCase::kGeneral;
}

template <int N>
inline void LinearSumData(realtype a, const realtype* xd, realtype b, const realtype* yd,
                          realtype* zd, sunindextype n_runtime) {
  const sunindextype n = Fixed<N>(n_runtime);
  const SumCase sum_case = CaseOf(a, b);
  if constexpr (N > 0) {
    realtype r[N];
    switch (sum_case) {
      case SumCase::kSum:
        for (int i = 0; i < N; ++i) r[i] = xd[i] + yd[i];
        break;
      case SumCase::kScaleSum:
        for (int i = 0; i < N; ++i) r[i] = a * (xd[i] + yd[i]);
        break;
      case SumCase::kScaleDiff:
        for (int i = 0; i < N; ++i) r[i] = a * (xd[i] - yd[i]);
        break;
      case SumCase::kGeneral:
        for (int i = 0; i < N; ++i) r[i] = a * xd[i] + b * yd[i];
        break;
    }
    for (int i = 0; i < N; ++i) zd[i] = r[i];
  } else {
    switch (sum_case) {
      case SumCase::kSum:
        for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
        break;
      case SumCase::kScaleSum:
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
        break;
      case SumCase::kScaleDiff:
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
        break;
      case SumCase::kGeneral:
        for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
        break;
    }
  }
}

template <int N>
inline void ScaleData(realtype c, const realtype* xd, realtype* zd, sunindextype n_runtime) {
  const sunindextype n = Fixed<N>(n_runtime);
  if constexpr (N > 0) {
    realtype r[N];
    for (int i = 0; i < N; ++i) r[i] = c * xd[i];
    for (int i = 0; i < N; ++i) zd[i] = r[i];
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
  }
}

void LinearSum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const realtype* xd = Data(x);
  const realtype* yd = Data(y);
  realtype* zd = Data(z);
  const sunindextype n = Length(x);
  ForEachLength(n, [&]<int N>() { LinearSumData<N>(a, xd, b, yd, zd, n); });
}

void Const(realtype c, N_Vector z) {
  realtype* zd = Data(z);
  const sunindextype n = Length(z);
  ForEachLength(n, [&]<int N>() {
    for (sunindextype i = 0, m = Fixed<N>(n); i < m; ++i) zd[i] = c;
  });
}

void Prod(N_Vector x, N_Vector y, N_Vector z) {
  const realtype *xd = Data(x), *yd = Data(y);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = xd[i] * yd[i];
}

void Div(N_Vector x, N_Vector y, N_Vector z) {
  const realtype *xd = Data(x), *yd = Data(y);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = xd[i] / yd[i];
}

void Scale(realtype c, N_Vector x, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  const sunindextype n = Length(x);
  ForEachLength(n, [&]<int N>() { ScaleData<N>(c, xd, zd, n); });
}

void Abs(N_Vector x, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = std::abs(xd[i]);
}

void Inv(N_Vector x, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = 1.0 / xd[i];
}

void AddConst(N_Vector x, realtype b, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = xd[i] + b;
}

realtype DotProd(N_Vector x, N_Vector y) {
  const realtype *xd = Data(x), *yd = Data(y);
  realtype sum = 0.0;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) sum += xd[i] * yd[i];
  return sum;
}

realtype MaxNorm(N_Vector x) {
  const realtype* xd = Data(x);
  realtype max = 0.0;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) {
    if (std::abs(xd[i]) > max) max = std::abs(xd[i]);
  }
  return max;
}

// The sum runs in index order, as the library's. Inlined into WrmsNorm (a million calls in the
// 60 s replay: as a call it cost 8 instructions each).
[[gnu::always_inline]] inline realtype WSqrSum(N_Vector x, N_Vector w) {
  const realtype *xd = Data(x), *wd = Data(w);
  const sunindextype n = Length(x);
  return ForEachLength(n, [&]<int N>() {
    realtype sum = 0.0;
    for (sunindextype i = 0, m = Fixed<N>(n); i < m; ++i) {
      const realtype p = xd[i] * wd[i];
      sum += p * p;
    }
    return sum;
  });
}

realtype WSqrSumMask(N_Vector x, N_Vector w, N_Vector id) {
  const realtype *xd = Data(x), *wd = Data(w), *idd = Data(id);
  realtype sum = 0.0;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) {
    if (idd[i] > 0.0) {
      const realtype p = xd[i] * wd[i];
      sum += p * p;
    }
  }
  return sum;
}

realtype WrmsNorm(N_Vector x, N_Vector w) {
  return std::sqrt(WSqrSum(x, w) / static_cast<realtype>(Length(x)));
}

realtype WrmsNormMask(N_Vector x, N_Vector w, N_Vector id) {
  return std::sqrt(WSqrSumMask(x, w, id) / static_cast<realtype>(Length(x)));
}

realtype Min(N_Vector x) {
  const realtype* xd = Data(x);
  realtype min = xd[0];
  for (sunindextype i = 1, n = Length(x); i < n; ++i) {
    if (xd[i] < min) min = xd[i];
  }
  return min;
}

realtype WL2Norm(N_Vector x, N_Vector w) { return std::sqrt(WSqrSum(x, w)); }

realtype L1Norm(N_Vector x) {
  const realtype* xd = Data(x);
  realtype sum = 0.0;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) sum += std::abs(xd[i]);
  return sum;
}

void Compare(realtype c, N_Vector x, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  for (sunindextype i = 0, n = Length(x); i < n; ++i) zd[i] = std::abs(xd[i]) >= c ? 1.0 : 0.0;
}

booleantype InvTest(N_Vector x, N_Vector z) {
  const realtype* xd = Data(x);
  realtype* zd = Data(z);
  booleantype no_zero = SUNTRUE;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) {
    if (xd[i] == 0.0) {
      no_zero = SUNFALSE;
    } else {
      zd[i] = 1.0 / xd[i];
    }
  }
  return no_zero;
}

booleantype ConstrMask(N_Vector c, N_Vector x, N_Vector m) {
  const realtype *cd = Data(c), *xd = Data(x);
  realtype* md = Data(m);
  bool violated = false;
  for (sunindextype i = 0, n = Length(x); i < n; ++i) {
    md[i] = 0.0;
    if (cd[i] == 0.0) continue;
    if ((std::abs(cd[i]) > 1.5 && xd[i] * cd[i] <= 0.0) ||
        (std::abs(cd[i]) > 0.5 && xd[i] * cd[i] < 0.0)) {
      md[i] = 1.0;
      violated = true;
    }
  }
  return violated ? SUNFALSE : SUNTRUE;
}

realtype MinQuotient(N_Vector num, N_Vector denom) {
  const realtype *nd = Data(num), *dd = Data(denom);
  bool first = true;
  realtype min = DBL_MAX;
  for (sunindextype i = 0, n = Length(num); i < n; ++i) {
    if (dd[i] == 0.0) continue;
    const realtype q = nd[i] / dd[i];
    if (first) {
      min = q;
      first = false;
    } else if (q < min) {
      min = q;
    }
  }
  return min;
}

// ---- fused and vector-array operations ---------------------------------------------------

// Each does what SUNDIALS' generic layer does when the operation is unset: a loop of the
// vector's own N_VScale / N_VLinearSum / N_VDotProd / N_VWrmsNorm over the vectors, the same
// operations on the same operands in the same order; only the dispatch through the library's
// wrappers, one per vector, goes.

// z = c_0 X_0, then z = c_i X_i + 1 z for i = 1 .. nvec - 1 (as N_VScale, then N_VLinearSum).
int LinearCombination(int nvec, realtype* c, N_Vector* x, N_Vector z) {
  const sunindextype n = Length(z);
  realtype* zd = Data(z);
  ForEachLength(n, [&]<int N>() {
    ScaleData<N>(c[0], Data(x[0]), zd, n);
    for (int i = 1; i < nvec; ++i) LinearSumData<N>(c[i], Data(x[i]), 1.0, zd, zd, n);
  });
  return 0;
}

// Z_i = a_i x + 1 Y_i.
int ScaleAddMulti(int nvec, realtype* a, N_Vector x, N_Vector* y, N_Vector* z) {
  const sunindextype n = Length(x);
  const realtype* xd = Data(x);
  ForEachLength(n, [&]<int N>() {
    for (int i = 0; i < nvec; ++i) LinearSumData<N>(a[i], xd, 1.0, Data(y[i]), Data(z[i]), n);
  });
  return 0;
}

int DotProdMulti(int nvec, N_Vector x, N_Vector* y, realtype* dotprods) {
  for (int i = 0; i < nvec; ++i) dotprods[i] = DotProd(x, y[i]);
  return 0;
}

int LinearSumVectorArray(int nvec, realtype a, N_Vector* x, realtype b, N_Vector* y,
                         N_Vector* z) {
  const sunindextype n = Length(z[0]);
  ForEachLength(n, [&]<int N>() {
    for (int i = 0; i < nvec; ++i) LinearSumData<N>(a, Data(x[i]), b, Data(y[i]), Data(z[i]), n);
  });
  return 0;
}

int ScaleVectorArray(int nvec, realtype* c, N_Vector* x, N_Vector* z) {
  const sunindextype n = Length(z[0]);
  ForEachLength(n, [&]<int N>() {
    for (int i = 0; i < nvec; ++i) ScaleData<N>(c[i], Data(x[i]), Data(z[i]), n);
  });
  return 0;
}

int ConstVectorArray(int nvec, realtype c, N_Vector* z) {
  for (int i = 0; i < nvec; ++i) Const(c, z[i]);
  return 0;
}

int WrmsNormVectorArray(int nvec, N_Vector* x, N_Vector* w, realtype* norms) {
  for (int i = 0; i < nvec; ++i) norms[i] = WrmsNorm(x[i], w[i]);
  return 0;
}

int WrmsNormMaskVectorArray(int nvec, N_Vector* x, N_Vector* w, N_Vector id, realtype* norms) {
  for (int i = 0; i < nvec; ++i) norms[i] = WrmsNormMask(x[i], w[i], id);
  return 0;
}

// ---- dense SUNMatrix -------------------------------------------------------------------------

int MatrixCopy(SUNMatrix a, SUNMatrix b) {
  if (SUNMatGetID(b) != SUNMATRIX_DENSE || SM_ROWS_D(a) != SM_ROWS_D(b) ||
      SM_COLUMNS_D(a) != SM_COLUMNS_D(b)) {
    return SUNMAT_ILL_INPUT;
  }
  const realtype* src = SM_DATA_D(a);
  realtype* dst = SM_DATA_D(b);
  for (sunindextype k = 0, n = SM_LDATA_D(a); k < n; ++k) dst[k] = src[k];
  return SUNMAT_SUCCESS;
}

// A = c A + I (the diagonal's c a_jj + 1 as the library's: the product, then the sum).
int MatrixScaleAddI(realtype c, SUNMatrix a) {
  const sunindextype rows_runtime = SM_ROWS_D(a), cols_runtime = SM_COLUMNS_D(a);
  realtype* d = SM_DATA_D(a);
  ForEachLength(rows_runtime == cols_runtime ? rows_runtime : 0, [&]<int N>() {
    const sunindextype rows = Fixed<N>(rows_runtime), cols = Fixed<N>(cols_runtime);
    for (sunindextype j = 0; j < cols; ++j) {
      realtype* col = d + j * rows;
      for (sunindextype i = 0; i < rows; ++i) col[i] *= c;
      if (j < rows) col[j] += 1.0;
    }
  });
  return SUNMAT_SUCCESS;
}

SUNMatrix MatrixClone(SUNMatrix a) {
  SUNMatrix b = SUNDenseMatrix(SM_ROWS_D(a), SM_COLUMNS_D(a), a->sunctx);
  if (b != nullptr) InstallDenseMatrixOps(b);
  return b;
}

// ---- dense SUNLinearSolver ------------------------------------------------------------------

// LU with partial pivoting in place, column by column: the multipliers below the diagonal are
// scaled by the pivot's reciprocal, as SUNDIALS' dense GETRF. Returns 0, or k + 1 if the k-th
// pivot is zero.
// N > 0 fixes the size at compile time (the loops unroll), N = 0 takes it from n.
template <sunindextype N>
sunindextype Factor(realtype* a, sunindextype n_runtime, sunindextype* p) {
  const sunindextype n = N > 0 ? N : n_runtime;
  for (sunindextype k = 0; k < n; ++k) {
    realtype* col_k = a + k * n;
    sunindextype l = k;
    for (sunindextype i = k + 1; i < n; ++i) {
      if (std::abs(col_k[i]) > std::abs(col_k[l])) l = i;
    }
    p[k] = l;
    if (col_k[l] == 0.0) return k + 1;
    if (l != k) {
      for (sunindextype j = 0; j < n; ++j) {
        realtype* col = a + j * n;
        const realtype t = col[l];
        col[l] = col[k];
        col[k] = t;
      }
    }
    const realtype mult = 1.0 / col_k[k];
    for (sunindextype i = k + 1; i < n; ++i) col_k[i] *= mult;
    for (sunindextype j = k + 1; j < n; ++j) {
      realtype* col_j = a + j * n;
      const realtype a_kj = col_j[k];
      if (a_kj != 0.0) {
        for (sunindextype i = k + 1; i < n; ++i) col_j[i] -= a_kj * col_k[i];
      }
    }
  }
  return 0;
}

template <sunindextype N>
void SolveFactoredInPlace(const realtype* a, sunindextype n_runtime, const sunindextype* p,
                          realtype* b) {
  const sunindextype n = N > 0 ? N : n_runtime;
  for (sunindextype k = 0; k < n; ++k) {
    const sunindextype pk = p[k];
    if (pk != k) {
      const realtype t = b[k];
      b[k] = b[pk];
      b[pk] = t;
    }
  }
  for (sunindextype k = 0; k < n - 1; ++k) {
    const realtype* col_k = a + k * n;
    for (sunindextype i = k + 1; i < n; ++i) b[i] -= col_k[i] * b[k];
  }
  for (sunindextype k = n - 1; k > 0; --k) {
    const realtype* col_k = a + k * n;
    b[k] /= col_k[k];
    for (sunindextype i = 0; i < k; ++i) b[i] -= col_k[i] * b[k];
  }
  b[0] /= a[0];
}

// With N fixed, the right-hand side is solved in a local copy (registers) and stored once.
template <sunindextype N>
void SolveFactored(const realtype* a, sunindextype n_runtime, const sunindextype* p, realtype* b) {
  if constexpr (N > 0) {
    realtype r[N];
    for (sunindextype i = 0; i < N; ++i) r[i] = b[i];
    SolveFactoredInPlace<N>(a, N, p, r);
    for (sunindextype i = 0; i < N; ++i) b[i] = r[i];
  } else {
    SolveFactoredInPlace<0>(a, n_runtime, p, b);
  }
}

SUNLinearSolverContent_Dense Content(SUNLinearSolver s) {
  return static_cast<SUNLinearSolverContent_Dense>(s->content);
}

int SolverSetup(SUNLinearSolver s, SUNMatrix a) {
  if (a == nullptr || SUNMatGetID(a) != SUNMATRIX_DENSE || SM_ROWS_D(a) != SM_COLUMNS_D(a)) {
    Content(s)->last_flag = SUNLS_ILL_INPUT;
    return SUNLS_ILL_INPUT;
  }
  const sunindextype n = SM_ROWS_D(a);
  realtype* d = SM_DATA_D(a);
  sunindextype* p = Content(s)->pivots;
  // The MSP25's hydraulics have 5 states (7 with the frame); the road simulators 16 and 30.
  Content(s)->last_flag = n == 5   ? Factor<5>(d, n, p)
                          : n == 7 ? Factor<7>(d, n, p)
                                   : Factor<0>(d, n, p);
  return Content(s)->last_flag > 0 ? SUNLS_LUFACT_FAIL : SUNLS_SUCCESS;
}

int SolverSolve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  if (a == nullptr || x == nullptr || b == nullptr) {
    Content(s)->last_flag = SUNLS_MEM_NULL;
    return SUNLS_MEM_NULL;
  }
  const sunindextype n = SM_ROWS_D(a);
  realtype* xd = NV_DATA_S(x);  // CVODE's vectors here are all serial ones
  const realtype* bd = NV_DATA_S(b);
  if (xd != bd) {
    for (sunindextype i = 0; i < n; ++i) xd[i] = bd[i];
  }
  const realtype* d = SM_DATA_D(a);
  const sunindextype* p = Content(s)->pivots;
  if (n == 5) {
    SolveFactored<5>(d, n, p, xd);
  } else if (n == 7) {
    SolveFactored<7>(d, n, p, xd);
  } else {
    SolveFactored<0>(d, n, p, xd);
  }
  Content(s)->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

// ---- Newton SUNNonlinearSolver ---------------------------------------------------------------

struct NewtonContent {
  SUNNonlinSolSysFn sys = nullptr;
  SUNNonlinSolLSetupFn lsetup = nullptr;
  SUNNonlinSolLSolveFn lsolve = nullptr;
  SUNNonlinSolConvTestFn ctest = nullptr;
  void* ctest_data = nullptr;
  N_Vector delta = nullptr;
  booleantype jcur = SUNFALSE;  // the Jacobian was updated by the last setup
  int curiter = 0;
  int maxiters = 3;
  long niters = 0;
  long nconvfails = 0;
};

NewtonContent& Newton(SUNNonlinearSolver s) { return *static_cast<NewtonContent*>(s->content); }

SUNNonlinearSolver_Type NewtonType(SUNNonlinearSolver) { return SUNNONLINEARSOLVER_ROOTFIND; }

int NewtonInitialize(SUNNonlinearSolver s) {
  NewtonContent& c = Newton(s);
  if (c.sys == nullptr || c.lsolve == nullptr || c.ctest == nullptr) return SUN_NLS_MEM_NULL;
  c.niters = 0;
  c.nconvfails = 0;
  c.jcur = SUNFALSE;
  return SUN_NLS_SUCCESS;
}

int NewtonSolve(SUNNonlinearSolver s, N_Vector y0, N_Vector ycor, N_Vector w, realtype tol,
                booleantype call_lsetup, void* mem) {
  if (s == nullptr || y0 == nullptr || ycor == nullptr || w == nullptr || mem == nullptr) {
    return SUN_NLS_MEM_NULL;
  }
  NewtonContent& c = Newton(s);
  if (c.sys == nullptr || c.lsolve == nullptr || (call_lsetup && c.lsetup == nullptr) ||
      c.ctest == nullptr) {
    return SUN_NLS_MEM_NULL;
  }
  N_Vector delta = c.delta;
  booleantype jbad = SUNFALSE;
  c.niters = 0;
  c.nconvfails = 0;
  int flag = SUN_NLS_SUCCESS;
  for (;;) {
    // F(ycor) into delta; the linear system's setup when asked.
    flag = c.sys(ycor, delta, mem);
    if (flag != SUN_NLS_SUCCESS) break;
    if (call_lsetup) {
      flag = c.lsetup(jbad, &c.jcur, mem);
      if (flag != SUN_NLS_SUCCESS) break;
    }
    c.curiter = 0;
    for (;;) {
      ++c.niters;
      delta->ops->nvscale(-1.0, delta, delta);
      flag = c.lsolve(delta, mem);
      if (flag != SUN_NLS_SUCCESS) break;
      ycor->ops->nvlinearsum(1.0, ycor, 1.0, delta, ycor);
      flag = c.ctest(s, ycor, delta, tol, w, c.ctest_data);
      if (flag == SUN_NLS_SUCCESS) {
        c.jcur = SUNFALSE;
        return SUN_NLS_SUCCESS;
      }
      if (flag != SUN_NLS_CONTINUE) break;
      if (++c.curiter >= c.maxiters) {
        flag = SUN_NLS_CONV_RECVR;
        break;
      }
      flag = c.sys(ycor, delta, mem);
      if (flag != SUN_NLS_SUCCESS) break;
    }
    // A recoverable failure with a Jacobian that is not current: once more, from ycor = 0, with
    // a fresh setup.
    if (flag > 0 && !c.jcur && c.lsetup != nullptr) {
      ++c.nconvfails;
      call_lsetup = SUNTRUE;
      jbad = SUNTRUE;
      ycor->ops->nvconst(0.0, ycor);
      continue;
    }
    break;
  }
  ++c.nconvfails;
  return flag;
}

int NewtonFree(SUNNonlinearSolver s) {
  if (s == nullptr) return SUN_NLS_SUCCESS;
  if (s->content != nullptr) {
    NewtonContent* c = static_cast<NewtonContent*>(s->content);
    if (c->delta != nullptr) N_VDestroy(c->delta);
    delete c;
    s->content = nullptr;
  }
  SUNNonlinSolFreeEmpty(s);
  return SUN_NLS_SUCCESS;
}

int NewtonSetSys(SUNNonlinearSolver s, SUNNonlinSolSysFn f) {
  if (f == nullptr) return SUN_NLS_ILL_INPUT;
  Newton(s).sys = f;
  return SUN_NLS_SUCCESS;
}

int NewtonSetLSetup(SUNNonlinearSolver s, SUNNonlinSolLSetupFn f) {
  Newton(s).lsetup = f;
  return SUN_NLS_SUCCESS;
}

int NewtonSetLSolve(SUNNonlinearSolver s, SUNNonlinSolLSolveFn f) {
  if (f == nullptr) return SUN_NLS_ILL_INPUT;
  Newton(s).lsolve = f;
  return SUN_NLS_SUCCESS;
}

int NewtonSetConvTest(SUNNonlinearSolver s, SUNNonlinSolConvTestFn f, void* data) {
  if (f == nullptr) return SUN_NLS_ILL_INPUT;
  Newton(s).ctest = f;
  Newton(s).ctest_data = data;
  return SUN_NLS_SUCCESS;
}

int NewtonSetMaxIters(SUNNonlinearSolver s, int maxiters) {
  if (maxiters < 1) return SUN_NLS_ILL_INPUT;
  Newton(s).maxiters = maxiters;
  return SUN_NLS_SUCCESS;
}

int NewtonNumIters(SUNNonlinearSolver s, long* n) {
  *n = Newton(s).niters;
  return SUN_NLS_SUCCESS;
}

int NewtonCurIter(SUNNonlinearSolver s, int* iter) {
  *iter = Newton(s).curiter;
  return SUN_NLS_SUCCESS;
}

int NewtonNumConvFails(SUNNonlinearSolver s, long* n) {
  *n = Newton(s).nconvfails;
  return SUN_NLS_SUCCESS;
}

}  // namespace

SUNNonlinearSolver NewNewtonSolver(N_Vector y) {
  if (y == nullptr) return nullptr;
  SUNNonlinearSolver s = SUNNonlinSolNewEmpty(y->sunctx);
  if (s == nullptr) return nullptr;
  auto* content = new NewtonContent;
  s->content = content;
  content->delta = N_VClone(y);
  if (content->delta == nullptr) {
    NewtonFree(s);
    return nullptr;
  }
  s->ops->gettype = NewtonType;
  s->ops->initialize = NewtonInitialize;
  s->ops->solve = NewtonSolve;
  s->ops->free = NewtonFree;
  s->ops->setsysfn = NewtonSetSys;
  s->ops->setlsetupfn = NewtonSetLSetup;
  s->ops->setlsolvefn = NewtonSetLSolve;
  s->ops->setctestfn = NewtonSetConvTest;
  s->ops->setmaxiters = NewtonSetMaxIters;
  s->ops->getnumiters = NewtonNumIters;
  s->ops->getcuriter = NewtonCurIter;
  s->ops->getnumconvfails = NewtonNumConvFails;
  return s;
}

void InstallVectorOps(N_Vector v) {
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = LinearSum;
  ops->nvconst = Const;
  ops->nvprod = Prod;
  ops->nvdiv = Div;
  ops->nvscale = Scale;
  ops->nvabs = Abs;
  ops->nvinv = Inv;
  ops->nvaddconst = AddConst;
  ops->nvdotprod = DotProd;
  ops->nvmaxnorm = MaxNorm;
  ops->nvwrmsnorm = WrmsNorm;
  ops->nvwrmsnormmask = WrmsNormMask;
  ops->nvmin = Min;
  ops->nvwl2norm = WL2Norm;
  ops->nvl1norm = L1Norm;
  ops->nvcompare = Compare;
  ops->nvinvtest = InvTest;
  ops->nvconstrmask = ConstrMask;
  ops->nvminquotient = MinQuotient;
  ops->nvdotprodlocal = DotProd;
  ops->nvmaxnormlocal = MaxNorm;
  ops->nvminlocal = Min;
  ops->nvl1normlocal = L1Norm;
  ops->nvinvtestlocal = InvTest;
  ops->nvconstrmasklocal = ConstrMask;
  ops->nvminquotientlocal = MinQuotient;
  ops->nvwsqrsumlocal = WSqrSum;
  ops->nvwsqrsummasklocal = WSqrSumMask;
  ops->nvlinearcombination = LinearCombination;
  ops->nvscaleaddmulti = ScaleAddMulti;
  ops->nvdotprodmulti = DotProdMulti;
  ops->nvlinearsumvectorarray = LinearSumVectorArray;
  ops->nvscalevectorarray = ScaleVectorArray;
  ops->nvconstvectorarray = ConstVectorArray;
  ops->nvwrmsnormvectorarray = WrmsNormVectorArray;
  ops->nvwrmsnormmaskvectorarray = WrmsNormMaskVectorArray;
}

void InstallDenseMatrixOps(SUNMatrix a) {
  a->ops->copy = MatrixCopy;
  a->ops->scaleaddi = MatrixScaleAddI;
  a->ops->clone = MatrixClone;
}

void InstallDenseSolverOps(SUNLinearSolver s) {
  s->ops->setup = SolverSetup;
  s->ops->solve = SolverSolve;
}

}  // namespace rigloop::rig_sim::sundials_kernels
