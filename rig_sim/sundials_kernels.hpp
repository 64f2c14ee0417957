// Compiled-here arithmetic for the SUNDIALS objects of CvodeSolver: the serial N_Vector's
// operations, the dense SUNMatrix's copy and I + cA, and the dense SUNLinearSolver's LU
// factorisation and solve, installed in place of the library's own function pointers.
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

namespace rigloop::rig_sim::sundials_kernels {

// Replaces the arithmetic operations of a serial N_Vector (N_VNew_Serial); clones made from it
// afterwards inherit them (N_VCloneEmpty copies the operations). The fused and vector-array
// operations are left as they are (unset by default: CVODE then falls back to N_VLinearSum and
// N_VScale, which are replaced).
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

}  // namespace rigloop::rig_sim::sundials_kernels
