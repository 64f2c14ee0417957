// Stop requests inside a fit (core/estimation_result.hpp StopFlag): the minimiser ends at the
// iteration after the flag is set; every family of the registry, with the flag set, ends its
// candidate as kStopped without a model and model selection fits nothing after it; a flag set
// from another thread during a long ARX least squares ends it long before its end; a flag that
// stays clear changes no number (bit for bit). Data simulated from a known OE system with
// seeded white input and noise.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/levenberg_marquardt.hpp"
#include "core/model_selection.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_model.hpp"
#include "core/state_space_pem.hpp"

namespace rigloop::core {
namespace {

using Clock = std::chrono::steady_clock;

// y = B/F u + e: F = 1 - 1.5 q^-1 + 0.7 q^-2, B = q^-1 (1 + 0.5 q^-1).
IoData Simulate(Eigen::Index n, unsigned seed) {
  Eigen::VectorXd one = Eigen::VectorXd::Ones(1), b(2), f(3);
  b << 1.0, 0.5;
  f << 1.0, -1.5, 0.7;
  const PolynomialModel truth = PolynomialModel::Siso(one, b, one, one, f, 1, 1e-3);
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd u(n), e(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    u(t) = normal(rng);
    e(t) = 0.1 * normal(rng);
  }
  return IoData::Siso(u, truth.Simulate(u) + e, 1e-3);
}

// F = (x - 3)^2 by its residual r = x - 3; sets *flag at the given Evaluate call.
class StoppingQuadratic : public LevenbergMarquardtProblem {
 public:
  StoppingQuadratic(StopFlag* flag, int stop_at) : flag_(flag), stop_at_(stop_at) {}
  bool Evaluate(const Eigen::VectorXd& x, double* cost) override {
    if (++evaluations == stop_at_) flag_->store(true);
    *cost = (x(0) - 3.0) * (x(0) - 3.0);
    return true;
  }
  void Linearize(const Eigen::VectorXd& x, GaussNewtonModel* model) override {
    model->jtj = Eigen::MatrixXd::Ones(1, 1);
    model->jtr = Eigen::VectorXd::Constant(1, x(0) - 3.0);
    model->scale = 1.0;
  }
  int evaluations = 0;

 private:
  StopFlag* flag_;
  int stop_at_;
};

TEST(EstimationStop, MinimiserThrowsAtTheIterationAfterTheFlagIsSet) {
  StopFlag flag{false};
  StoppingQuadratic problem(&flag, 2);  // the start, then the first trial step
  LevenbergMarquardtOptions options;
  options.stop = &flag;
  options.gradient_tolerance = 0.0;  // would converge at once otherwise
  options.step_tolerance = 0.0;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(1);
  EXPECT_THROW(MinimizeLevenbergMarquardt(options, problem, &x), EstimationStopped);
  EXPECT_EQ(problem.evaluations, 2);  // no evaluation after the one that set the flag
}

// Every family: the flag set before the fit gives kStopped, no model, and the candidates after
// the stopped one are not fitted; nothing is chosen.
TEST(EstimationStop, EveryFamilyEndsStoppedAndSelectionFitsNothingAfter) {
  const IoData data = Simulate(3000, 7);
  const IoData estimation = data.Range(0, 2000);
  const IoData validation = data.Range(2000, 3000);
  StopFlag flag{true};
  for (const std::string spec : {"arx:2,2,1", "iv4:2,2,1", "armax:2,2,2,1", "ararx:2,2,1,1",
                                 "oe:2,2,1", "bj:2,1,1,2,1", "pem:0,2,1,1,2,1", "ss:2",
                                 "ssest:2", "hw:2,2,1"}) {
    int fitted = 0;
    ModelSelectionOptions options;
    options.stop = &flag;
    options.on_fitted = [&fitted](const CandidateFit&) { ++fitted; };
    const ModelSelection s = SelectModel({spec, "arx:1,1,1"}, estimation, validation, options);
    EXPECT_TRUE(s.stopped) << spec;
    EXPECT_EQ(s.chosen, -1) << spec;
    ASSERT_EQ(s.candidates.size(), 1u) << spec;
    EXPECT_EQ(fitted, 1) << spec;
    const CandidateFit& c = s.candidates[0];
    EXPECT_TRUE(c.failed) << spec;
    EXPECT_EQ(c.summary.status, EstimationStatus::kStopped) << spec;
    EXPECT_EQ(ToString(c.summary.status), "stopped");
    EXPECT_EQ(c.model, nullptr) << spec;
  }
}

// A request from another thread 50 ms into a least squares of 20 blocks of 1024 rows and 601
// parameters (each block a QR of 1626 x 602: about 1e9 flops) is seen at the next block.
TEST(EstimationStop, ALongArxFitStopsSoonAfterTheRequest) {
  const IoData data = Simulate(21000, 3);
  StopFlag flag{false};
  Clock::time_point requested;
  std::thread requester([&flag, &requested] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    requested = Clock::now();
    flag.store(true);
  });
  const auto start = Clock::now();
  bool stopped = false;
  try {
    (void)EstimateArx(data, PolynomialOrders::Arx(300, 301, 1), &flag);
  } catch (const EstimationStopped&) {
    stopped = true;
  }
  const auto end = Clock::now();
  requester.join();
  ASSERT_TRUE(stopped) << "the fit ended before the request (it takes seconds of CPU)";
  const double after = std::chrono::duration<double>(end - requested).count();
  const double whole = std::chrono::duration<double>(end - start).count();
  std::printf("stopped %.3f s after the request (%.3f s into the fit)\n", after, whole);
  // One block is about 1e9 flops; the bound leaves room for a loaded machine and sanitizers.
  EXPECT_LT(after, 20.0);
}

// A flag that is never set changes nothing: the same coefficients bit for bit as without one.
TEST(EstimationStop, AClearFlagChangesNoNumber) {
  const IoData data = Simulate(3000, 11);
  StopFlag clear{false};
  const PolynomialOrders arx = PolynomialOrders::Arx(4, 4, 1);
  EXPECT_TRUE(EstimateArx(data, arx).model.Parameters() ==
              EstimateArx(data, arx, &clear).model.Parameters());
  EXPECT_TRUE(EstimateIv4(data, arx).model.Parameters() ==
              EstimateIv4(data, arx, &clear).model.Parameters());
  PemOptions with;
  with.stop = &clear;
  for (const PolynomialOrders& o : {PolynomialOrders::Oe(2, 2, 1),
                                    PolynomialOrders::Bj(2, 1, 1, 2, 1),
                                    PolynomialOrders::Armax(2, 2, 2, 1)}) {
    const PolynomialEstimate a = EstimatePem(data, o);
    const PolynomialEstimate b = EstimatePem(data, o, with);
    EXPECT_TRUE(a.model.Parameters() == b.model.Parameters()) << o.ToString();
    EXPECT_EQ(a.summary.iterations, b.summary.iterations) << o.ToString();
  }
  SubspaceOptions subspace;
  subspace.order = 2;
  SubspaceOptions subspace_with = subspace;
  subspace_with.stop = &clear;
  StateSpacePemOptions refine_with;
  refine_with.stop = &clear;
  const StateSpacePemResult a =
      EstimateStateSpacePem(data.inputs(), data.outputs(), subspace, {}, data.ts());
  const StateSpacePemResult b =
      EstimateStateSpacePem(data.inputs(), data.outputs(), subspace_with, refine_with, data.ts());
  EXPECT_TRUE(a.model.a() == b.model.a());
  EXPECT_TRUE(a.model.b() == b.model.b());
  EXPECT_TRUE(a.model.k() == b.model.k());
}

}  // namespace
}  // namespace rigloop::core
