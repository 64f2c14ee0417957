// Compiled-here arithmetic for the SUNDIALS objects of CvodeSolver: the serial N_Vector's
// operations, the dense SUNMatrix's copy and I + cA, and the dense SUNLinearSolver's LU
// factorisation and solve, installed in place of the library's own function pointers; and a
// Newton nonlinear solver in place of SUNNonlinSol_Newton.
//
// Why: the Debian 12 build of SUNDIALS 6.4.1 (libsundials-cvode6 6.4.1+dfsg1-3) is compiled
// without optimisation (its disassembly keeps every local on the stack), and for the 5-16 states
// of the rig simulators CVODE's time goes into these small loops (docs/performance.md, "Rig
// simulator"). Every function here performs the same floating-point operations in the same order
// as the SUNDIALS serial/dense implementation it replaces (including the special cases of
// N_VLinearSum, a == b and a == -b, that round differently), so an integration gives the same
// result bit for bit; only the instructions around the arithmetic change. The objects stay the
// library's own (content, clone, destroy, array access), so every SUNDIALS call on them works as
// before. Internal to rig_sim: only cvode_solver.cpp includes this header.
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nonlinearsolver.h>

namespace rigloop::rig_sim::sundials_kernels {

// Replaces the arithmetic operations of a serial N_Vector (N_VNew_Serial); clones made from it
// afterwards inherit them (N_VCloneEmpty copies the operations). The fused and vector-array
// operations (N_VLinearCombination, N_VScaleAddMulti, ...) are set too, each computing what the
// library's generic fallback for an unset one computes (N_VScale, then N_VLinearSum per vector,
// in that order), not what the serial vector's own fused operations would: the same bits as
// with them unset.
// @pre v is a serial N_Vector.
void InstallVectorOps(N_Vector v);

// Replaces copy, I + cA and clone (so that CVODE's saved Jacobian, a clone, has them too) of a
// dense SUNMatrix (SUNDenseMatrix).
// @pre a is a dense SUNMatrix.
void InstallDenseMatrixOps(SUNMatrix a);

// Replaces setup (the LU factorisation with partial pivoting) and solve of a dense
// SUNLinearSolver (SUNLinSol_Dense); its content (pivots, last flag) stays the library's.
// @pre s is a SUNLinSol_Dense solver, used with a dense SUNMatrix.
void InstallDenseSolverOps(SUNLinearSolver s);

// A Newton SUNNonlinearSolver for CVODE (CVodeSetNonlinearSolver), the iteration of SUNDIALS'
// SUNNonlinSol_Newton step for step: per attempt the residual F(ycor) (CVODE's function), the
// linear setup when asked, then up to max_iters corrections delta = -(LSolve of F), ycor +=
// delta, CVODE's convergence test after each; a recoverable failure with a Jacobian that is not
// current retries once from ycor = 0 with a fresh setup. The counters (iterations, convergence
// failures, the current iteration CVODE's test reads) and the jcur flag behave as the library
// solver's, so CVODE takes the same steps. What differs: its vector operations go to the
// kernels above directly, not through the library's wrappers.
// `y` is the template the correction work vector is cloned from (a serial vector with the ops
// installed). The caller owns the result (SUNNonlinSolFree); CVODE does not free it.
SUNNonlinearSolver NewNewtonSolver(N_Vector y);

}  // namespace rigloop::rig_sim::sundials_kernels
