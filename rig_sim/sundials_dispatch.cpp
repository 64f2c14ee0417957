#include "rig_sim/sundials_dispatch.hpp"

#include <dlfcn.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_math.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

#include <cmath>
#include <cstdlib>

namespace rigloop::rig_sim::sundials_dispatch {
namespace {

// The library's own definition of `name`: the next one after this executable in the lookup order.
// Used only where the library itself falls back (an optional operation the object leaves unset).
template <typename Function>
Function* LibraryFunction(const char* name) {
  void* symbol = dlsym(RTLD_NEXT, name);
  if (symbol == nullptr) std::abort();  // linked against SUNDIALS, so it is there
  return reinterpret_cast<Function*>(symbol);
}

}  // namespace

bool ResolvedHere() {
  return dlsym(RTLD_DEFAULT, "N_VLinearSum") == reinterpret_cast<void*>(&N_VLinearSum);
}

}  // namespace rigloop::rig_sim::sundials_dispatch

using rigloop::rig_sim::sundials_dispatch::LibraryFunction;

// ---- N_Vector: each forwards to the operation of the vector the 6.4.1 library reads it from --

void N_VLinearSum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  z->ops->nvlinearsum(a, x, b, y, z);
}

void N_VConst(realtype c, N_Vector z) { z->ops->nvconst(c, z); }

void N_VScale(realtype c, N_Vector x, N_Vector z) { z->ops->nvscale(c, x, z); }

realtype N_VWrmsNorm(N_Vector x, N_Vector w) { return x->ops->nvwrmsnorm(x, w); }

realtype* N_VGetArrayPointer(N_Vector v) { return v->ops->nvgetarraypointer(v); }

int N_VLinearCombination(int nvec, realtype* c, N_Vector* x, N_Vector z) {
  if (z->ops->nvlinearcombination != nullptr) return z->ops->nvlinearcombination(nvec, c, x, z);
  static auto* const library = LibraryFunction<decltype(N_VLinearCombination)>("N_VLinearCombination");
  return library(nvec, c, x, z);
}

int N_VScaleAddMulti(int nvec, realtype* a, N_Vector x, N_Vector* y, N_Vector* z) {
  if (x->ops->nvscaleaddmulti != nullptr) return x->ops->nvscaleaddmulti(nvec, a, x, y, z);
  static auto* const library = LibraryFunction<decltype(N_VScaleAddMulti)>("N_VScaleAddMulti");
  return library(nvec, a, x, y, z);
}

int N_VScaleVectorArray(int nvec, realtype* c, N_Vector* x, N_Vector* z) {
  if (z[0]->ops->nvscalevectorarray != nullptr) return z[0]->ops->nvscalevectorarray(nvec, c, x, z);
  static auto* const library = LibraryFunction<decltype(N_VScaleVectorArray)>("N_VScaleVectorArray");
  return library(nvec, c, x, z);
}

// ---- SUNMatrix, SUNLinearSolver, SUNNonlinearSolver ---------------------------------------

SUNMatrix_ID SUNMatGetID(SUNMatrix a) { return a->ops->getid(a); }

int SUNMatCopy(SUNMatrix a, SUNMatrix b) { return a->ops->copy(a, b); }

int SUNMatScaleAddI(realtype c, SUNMatrix a) { return a->ops->scaleaddi(c, a); }

SUNLinearSolver_Type SUNLinSolGetType(SUNLinearSolver s) { return s->ops->gettype(s); }

int SUNLinSolSetZeroGuess(SUNLinearSolver s, booleantype onoff) {
  return s->ops->setzeroguess != nullptr ? s->ops->setzeroguess(s, onoff) : SUNLS_SUCCESS;
}

int SUNLinSolSetup(SUNLinearSolver s, SUNMatrix a) {
  return s->ops->setup != nullptr ? s->ops->setup(s, a) : SUNLS_SUCCESS;
}

int SUNLinSolSolve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype tol) {
  return s->ops->solve(s, a, x, b, tol);
}

int SUNNonlinSolSolve(SUNNonlinearSolver nls, N_Vector y0, N_Vector y, N_Vector w, realtype tol,
                      booleantype call_lsetup, void* mem) {
  return nls->ops->solve(nls, y0, y, w, tol, call_lsetup, mem);
}

int SUNNonlinSolGetNumIters(SUNNonlinearSolver nls, long int* niters) {
  if (nls->ops->getnumiters != nullptr) return nls->ops->getnumiters(nls, niters);
  *niters = 0;
  return SUN_NLS_SUCCESS;
}

int SUNNonlinSolGetCurIter(SUNNonlinearSolver nls, int* iter) {
  if (nls->ops->getcuriter != nullptr) return nls->ops->getcuriter(nls, iter);
  *iter = -1;
  return SUN_NLS_SUCCESS;
}

int SUNNonlinSolGetNumConvFails(SUNNonlinearSolver nls, long int* nconvfails) {
  if (nls->ops->getnumconvfails != nullptr) return nls->ops->getnumconvfails(nls, nconvfails);
  *nconvfails = 0;
  return SUN_NLS_SUCCESS;
}

// ---- sundials_math: the library's operations in its order ---------------------------------

// base^exponent as a product of |exponent| factors from 1, the reciprocal for exponent < 0.
realtype SUNRpowerI(realtype base, int exponent) {
  realtype product = 1.0;
  const int factors = std::abs(exponent);
  for (int i = 1; i <= factors; ++i) product *= base;
  if (exponent < 0) product = 1.0 / product;
  return product;
}

// 0 for base <= 0, else pow (a NaN base goes to pow, as in the library).
realtype SUNRpowerR(realtype base, realtype exponent) {
  if (base <= 0.0) return 0.0;
  return std::pow(base, exponent);
}
