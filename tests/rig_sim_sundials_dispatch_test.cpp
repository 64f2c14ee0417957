// rig_sim/sundials_dispatch: SUNDIALS' own calls of its dispatch functions reach the compiled
// ones of rig_sim in an executable that links rig_sim, and each gives the library's function's
// result bit for bit (the library's is called through dlsym RTLD_NEXT) on seeded data, for
// vectors with the kernels' operations and for plain library vectors, whose unset fused
// operations take the library's fallback.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_math.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "rig_sim/sundials_dispatch.hpp"
#include "rig_sim/sundials_kernels.hpp"
#include "tests/support/sundials_vectors.hpp"

namespace rigloop::rig_sim {
namespace {

using rigloop::testing::SameBits;
using rigloop::testing::Vector;

template <typename Function>
Function* Library(const char* name) {
  return reinterpret_cast<Function*>(dlsym(RTLD_NEXT, name));
}

class SundialsDispatch : public ::testing::Test {
 protected:
  // A serial vector of n seeded values, with the kernels' operations when `kernels`.
  Vector Make(int n, bool kernels) {
    Vector v(N_VNew_Serial(n, context_.ctx));
    if (kernels) sundials_kernels::InstallVectorOps(v.get());
    std::normal_distribution<double> g(0.0, 10.0);
    for (int i = 0; i < n; ++i) NV_Ith_S(v.get(), i) = g(rng_);
    return v;
  }
  Vector Copy(N_Vector v) {
    Vector c(N_VClone(v));
    std::memcpy(NV_DATA_S(c.get()), NV_DATA_S(v),
                sizeof(double) * static_cast<std::size_t>(NV_LENGTH_S(v)));
    return c;
  }

  rigloop::testing::SundialsContext context_;
  std::mt19937 rng_{31};
};

TEST_F(SundialsDispatch, TheLibrarysCallsResolveToTheCompiledFunctions) {
  EXPECT_TRUE(sundials_dispatch::ResolvedHere());
  for (const char* name : {"N_VLinearSum", "N_VScale", "SUNLinSolSolve", "SUNRpowerR"}) {
    EXPECT_NE(dlsym(RTLD_DEFAULT, name), dlsym(RTLD_NEXT, name)) << name;
  }
}

TEST_F(SundialsDispatch, VectorOperationsGiveTheLibrarysBits) {
  auto* linear_sum = Library<decltype(N_VLinearSum)>("N_VLinearSum");
  auto* scale = Library<decltype(N_VScale)>("N_VScale");
  auto* wrms_norm = Library<decltype(N_VWrmsNorm)>("N_VWrmsNorm");
  auto* combination = Library<decltype(N_VLinearCombination)>("N_VLinearCombination");
  auto* scale_add_multi = Library<decltype(N_VScaleAddMulti)>("N_VScaleAddMulti");
  auto* scale_array = Library<decltype(N_VScaleVectorArray)>("N_VScaleVectorArray");
  ASSERT_TRUE(linear_sum && scale && wrms_norm && combination && scale_add_multi && scale_array);
  for (bool kernels : {true, false}) {  // plain vectors: the fused ops unset, the fallbacks
    for (int n : {1, 5, 7, 30}) {
      SCOPED_TRACE(::testing::Message() << "kernels " << kernels << ", n " << n);
      Vector x = Make(n, kernels), y = Make(n, kernels), z = Make(n, kernels);
      Vector z_lib = Copy(z.get());
      N_VLinearSum(0.37, x.get(), -1.0, y.get(), z.get());
      linear_sum(0.37, x.get(), -1.0, y.get(), z_lib.get());
      EXPECT_TRUE(SameBits(z.get(), z_lib.get()));
      N_VScale(-2.5e-3, x.get(), z.get());
      scale(-2.5e-3, x.get(), z_lib.get());
      EXPECT_TRUE(SameBits(z.get(), z_lib.get()));
      EXPECT_TRUE(SameBits(N_VWrmsNorm(x.get(), y.get()), wrms_norm(x.get(), y.get())));

      double c[3] = {1.0, -0.61, 3.3e2};
      N_Vector xs[3] = {x.get(), y.get(), z.get()};
      Vector w = Make(n, kernels), w_lib = Copy(w.get());
      EXPECT_EQ(N_VLinearCombination(3, c, xs, w.get()), combination(3, c, xs, w_lib.get()));
      EXPECT_TRUE(SameBits(w.get(), w_lib.get()));

      Vector y2 = Make(n, kernels), z2 = Make(n, kernels), z2_lib = Copy(z2.get());
      Vector z3 = Make(n, kernels), z3_lib = Copy(z3.get());
      N_Vector ys[2] = {y.get(), y2.get()}, zs[2] = {z2.get(), z3.get()};
      N_Vector zs_lib[2] = {z2_lib.get(), z3_lib.get()};
      EXPECT_EQ(N_VScaleAddMulti(2, c + 1, x.get(), ys, zs),
                scale_add_multi(2, c + 1, x.get(), ys, zs_lib));
      EXPECT_TRUE(SameBits(z2.get(), z2_lib.get()) && SameBits(z3.get(), z3_lib.get()));
      EXPECT_EQ(N_VScaleVectorArray(2, c + 1, ys, zs), scale_array(2, c + 1, ys, zs_lib));
      EXPECT_TRUE(SameBits(z2.get(), z2_lib.get()) && SameBits(z3.get(), z3_lib.get()));
    }
  }
}

TEST_F(SundialsDispatch, PowersGiveTheLibrarysBits) {
  auto* power_i = Library<decltype(SUNRpowerI)>("SUNRpowerI");
  auto* power_r = Library<decltype(SUNRpowerR)>("SUNRpowerR");
  ASSERT_TRUE(power_i && power_r);
  std::uniform_real_distribution<double> base(-3.0, 3.0), exponent(-4.0, 4.0);
  for (int k = 0; k < 2000; ++k) {
    const double b = base(rng_), e = exponent(rng_);
    const int ei = k % 13 - 6;
    EXPECT_TRUE(SameBits(SUNRpowerI(b, ei), power_i(b, ei))) << b << " ^ " << ei;
    EXPECT_TRUE(SameBits(SUNRpowerR(b, e), power_r(b, e))) << b << " ^ " << e;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double b : {0.0, -0.0, nan, std::numeric_limits<double>::infinity(), 1e-300}) {
    EXPECT_TRUE(SameBits(SUNRpowerR(b, 0.2), power_r(b, 0.2))) << b;
    EXPECT_TRUE(SameBits(SUNRpowerI(b, -3), power_i(b, -3))) << b;
  }
}

}  // namespace
}  // namespace rigloop::rig_sim
