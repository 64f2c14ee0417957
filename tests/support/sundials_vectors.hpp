// The SUNDIALS handles and bitwise comparisons of the rig_sim SUNDIALS tests (sundials_kernels,
// sundials_dispatch): a context and serial vectors with owners, and "the same bits" for doubles
// and vectors (no tolerance: those units promise the library's operations in its order).
#pragma once

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <cstddef>
#include <cstring>
#include <memory>

namespace rigloop::testing {

struct SundialsContext {
  SUNContext ctx = nullptr;
  SundialsContext() { SUNContext_Create(nullptr, &ctx); }
  ~SundialsContext() { SUNContext_Free(&ctx); }
  SundialsContext(const SundialsContext&) = delete;
  SundialsContext& operator=(const SundialsContext&) = delete;
};

struct VectorDeleter {
  void operator()(_generic_N_Vector* v) const { N_VDestroy(v); }
};
using Vector = std::unique_ptr<_generic_N_Vector, VectorDeleter>;

inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Same length and the same bits in every element.
inline bool SameBits(N_Vector a, N_Vector b) {
  return N_VGetLength(a) == N_VGetLength(b) &&
         std::memcmp(N_VGetArrayPointer(a), N_VGetArrayPointer(b),
                     sizeof(double) * static_cast<std::size_t>(N_VGetLength(a))) == 0;
}

}  // namespace rigloop::testing
