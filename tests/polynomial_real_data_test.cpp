// Every polynomial structure on the measured data sets of tests/data with their suggested
// splits (the table of docs/identification.md comes from the same runs via `rigloop identify`).
#include <cmath>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/fit_metrics.hpp"
#include "core/polynomial_estimation.hpp"
#include "services/io/csv.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::core {
namespace {

struct RealData {
  std::string file;
  Eigen::Index est_begin, est_end, val_begin, val_end;
  int n;   // model order used for every polynomial
  int nk;  // input delay
};

// Splits from the sidecars' suggested_split (0-based, half-open); where a sidecar has none
// (ballbeam, exchanger), the 70/30 protocol of slra ident/test_daisy.m it cites.
const std::vector<RealData>& Sets() {
  static const std::vector<RealData> sets = {
      {"daisy_dryer.csv", 0, 500, 500, 1000, 2, 3},
      {"hydraulic_actuator.csv", 0, 512, 512, 1024, 3, 1},
      {"daisy_flutter.csv", 0, 600, 600, 1024, 3, 0},
      {"daisy_robot_arm.csv", 0, 512, 512, 1024, 4, 1},
      {"daisy_ballbeam.csv", 0, 700, 700, 1000, 2, 1},
      {"daisy_exchanger.csv", 0, 2800, 2800, 4000, 2, 1},
      {"mr_damper.csv", 0, 2000, 2000, 3499, 3, 1},
  };
  return sets;
}

std::vector<PolynomialOrders> Structures(int n, int nk) {
  return {PolynomialOrders::Arx(n, n, nk),        PolynomialOrders::Armax(n, n, n, nk),
          PolynomialOrders::Ararx(n, n, 1, nk),    PolynomialOrders::Oe(n, n, nk),
          PolynomialOrders::Bj(n, n, n, n, nk),    PolynomialOrders::Pem(n, n, n, 1, 1, nk)};
}

void PrintTo(const RealData& set, std::ostream* out) { *out << set.file; }

class RealDataTest : public ::testing::TestWithParam<RealData> {};

TEST_P(RealDataTest, EveryStructureGivesAValidationFit) {
  const RealData& set = GetParam();
  const services::io::CsvTable table =
      services::io::ReadCsv(rigloop::testing::DataPath(set.file));
  const IoData all = IoData::Siso(table.Column("u"), table.Column("y"));
  const IoData est = all.Range(set.est_begin, set.est_end).Detrended(Detrend::kMean);
  const IoData val = all.Range(set.val_begin, set.val_end).Detrended(Detrend::kMean);
  double best_fit = -std::numeric_limits<double>::infinity();
  for (const PolynomialOrders& orders : Structures(set.n, set.nk)) {
    const PolynomialEstimate e = EstimatePem(est, orders);
    const Eigen::VectorXd sim = e.model.Predict(val.output(0), val.inputs(),
                                                PolynomialModel::kInfiniteHorizon,
                                                InitialState::kEstimate);
    const double fit = FitPercent(val.output(0), sim);
    const double fit1 = FitPercent(val.output(0), e.model.Predict(val.output(0), val.inputs(), 1,
                                                                  InitialState::kEstimate));
    EXPECT_TRUE(std::isfinite(fit)) << set.file << " " << orders.ToString();
    EXPECT_TRUE(std::isfinite(fit1)) << set.file << " " << orders.ToString();
    EXPECT_NE(e.summary.status, EstimationStatus::kIllConditioned)
        << set.file << " " << orders.ToString() << ": " << e.summary.BriefReport();
    best_fit = std::max(best_fit, fit);
    if (e.summary.status == EstimationStatus::kConverged && e.summary.iterations > 0) {
      // A converged estimate is a local optimum: refining it finds no lower loss.
      const PolynomialEstimate again = RefinePem(est, e.model);
      EXPECT_GE(again.summary.loss, e.summary.loss * (1.0 - 1e-6))
          << set.file << " " << orders.ToString();
    }
  }
  // A linear model explains at least a third of the validation output's variation in
  // simulation on every one of these records.
  EXPECT_GT(best_fit, 33.0) << set.file;
}

INSTANTIATE_TEST_SUITE_P(Sets, RealDataTest, ::testing::ValuesIn(Sets()),
                         [](const ::testing::TestParamInfo<RealData>& info) {
                           std::string name = info.param.file.substr(0, info.param.file.find('.'));
                           return name;
                         });

}  // namespace
}  // namespace rigloop::core
