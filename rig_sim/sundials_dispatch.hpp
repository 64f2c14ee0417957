// SUNDIALS' generic dispatch functions that CVODE calls in every step (N_VLinearSum, N_VScale,
// N_VWrmsNorm, SUNLinSolSolve, SUNNonlinSolGetCurIter, SUNRpowerR, ...), defined again in
// rig_sim, compiled with optimisation.
//
// Why: each of them only forwards to the object's own function pointer (the vector's, the
// matrix's, the solver's), but Debian 12's libsundials_cvode 6.4.1 is built at -O0, so every
// forward costs about 20 instructions of stack traffic, and CVODE makes about 40 such calls a
// step (docs/performance.md, "Issue 17, fourth pass"). The library calls them through its PLT
// (they are exported, default visibility, and the library is not linked -Bsymbolic), so the
// dynamic linker binds those calls to the first definition in the process: the executable's,
// these. Each does what the 6.4.1 library's does (read off its disassembly): the same function
// pointer of the same argument, its result returned unchanged; where the library falls back
// for an unset optional operation, these call the library's own function (dlsym RTLD_NEXT). No
// arithmetic is done here except SUNRpowerI's product loop and SUNRpowerR's pow, the library's
// operations in its order, so every integration stays the same bit for bit.
// Internal to rig_sim.
#pragma once

namespace rigloop::rig_sim::sundials_dispatch {

// True when SUNDIALS' calls resolve to the definitions of this file (the executable exports
// them, as it does when rig_sim is linked into it statically); false when the library's own
// are used (nothing is wrong then, only slower).
bool ResolvedHere();

}  // namespace rigloop::rig_sim::sundials_dispatch
