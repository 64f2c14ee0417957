#include "core/io_data.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/support/eigen_compare.hpp"

namespace rigloop::core {
namespace {

using rigloop::testing::AllNearAbs;

TEST(IoDataTest, RejectsNanNamingChannelAndSample) {
  Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(10, 0.0, 1.0);
  Eigen::VectorXd y = u;
  y(7) = std::numeric_limits<double>::quiet_NaN();
  try {
    IoData::Siso(u, y);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'y'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sample 7"), std::string::npos) << e.what();
  }
  Eigen::VectorXd u_inf = u;
  u_inf(2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(IoData::Siso(u_inf, u), std::invalid_argument);
}

TEST(IoDataTest, RejectsMismatchedLengthsAndBadTs) {
  EXPECT_THROW(IoData::Siso(Eigen::VectorXd::Ones(5), Eigen::VectorXd::Ones(6)),
               std::invalid_argument);
  EXPECT_THROW(IoData::Siso(Eigen::VectorXd::Ones(5), Eigen::VectorXd::Ones(5), 0.0),
               std::invalid_argument);
  EXPECT_THROW(IoData(Eigen::MatrixXd::Ones(5, 2), Eigen::MatrixXd::Ones(5, 1), 1.0, {"a"}),
               std::invalid_argument);
}

TEST(IoDataTest, ConstantInputIsReported) {
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(20, 3.0);
  const Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(20, 0.0, 1.0);
  const IoData data = IoData::Siso(u, y, 1.0, "valve", "force");
  ASSERT_EQ(data.ConstantInputs().size(), 1u);
  EXPECT_EQ(data.ConstantInputs()[0], "valve");
  EXPECT_TRUE(data.ConstantOutputs().empty());
  EXPECT_THROW(data.RequireExcitation(), std::invalid_argument);
}

TEST(IoDataTest, LinearDetrendRemovesLineAndMeanDetrendRemovesMean) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Index n = 200;
  Eigen::VectorXd x(n);
  Eigen::VectorXd w(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    w(t) = noise(rng);
    x(t) = 5.0 - 0.3 * static_cast<double>(t) + w(t);
  }
  const Eigen::VectorXd lin = DetrendSignal(x, Detrend::kLinear);
  // The residual line fit of a detrended signal has zero mean and zero slope.
  const Eigen::ArrayXd t = Eigen::ArrayXd::LinSpaced(n, 0.0, static_cast<double>(n - 1));
  EXPECT_NEAR(lin.mean(), 0.0, 1e-10);
  EXPECT_NEAR((lin.array() * (t - t.mean())).sum(), 0.0, 1e-7);
  // The trend removed is close to the true line (noise only perturbs it by ~1/sqrt(n)).
  EXPECT_LT((lin - w).cwiseAbs().maxCoeff(), 0.5);
  const Eigen::VectorXd mean = DetrendSignal(x, Detrend::kMean);
  EXPECT_NEAR(mean.mean(), 0.0, 1e-10);
  EXPECT_TRUE(AllNearAbs(mean, x.array() - x.mean(), 1e-12));
  EXPECT_TRUE(AllNearAbs(DetrendSignal(x, Detrend::kNone), x, 0.0));
}

TEST(IoDataTest, RangeSelectsHalfOpenSamples) {
  const Eigen::VectorXd u = Eigen::VectorXd::LinSpaced(10, 0.0, 9.0);
  const IoData data = IoData::Siso(u, 2.0 * u, 0.5);
  const IoData part = data.Range(3, 7);
  ASSERT_EQ(part.samples(), 4);
  EXPECT_NEAR(part.inputs()(0, 0), 3.0, 1e-15);
  EXPECT_NEAR(part.outputs()(3, 0), 12.0, 1e-15);
  EXPECT_NEAR(part.ts(), 0.5, 1e-15);
  EXPECT_THROW(data.Range(7, 7), std::invalid_argument);
  EXPECT_THROW(data.Range(0, 11), std::invalid_argument);
}

TEST(IoDataTest, ParsesSampleRanges) {
  const SampleRange r = ParseSampleRange("10:250", 1000);
  EXPECT_EQ(r.begin, 10);
  EXPECT_EQ(r.end, 250);
  EXPECT_EQ(ParseSampleRange("500:", 1000).end, 1000);
  EXPECT_THROW(ParseSampleRange("5", 1000), std::invalid_argument);
  EXPECT_THROW(ParseSampleRange("a:5", 1000), std::invalid_argument);
  EXPECT_THROW(ParseSampleRange("5:5", 1000), std::invalid_argument);
  EXPECT_THROW(ParseSampleRange("0:1001", 1000), std::invalid_argument);
  EXPECT_THROW(ParseSampleRange("-1:5", 1000), std::invalid_argument);
  EXPECT_EQ(DetrendFromString("linear"), Detrend::kLinear);
  EXPECT_THROW(DetrendFromString("quadratic"), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::core
