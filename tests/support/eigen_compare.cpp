#include "tests/support/eigen_compare.hpp"

#include <cmath>
#include <sstream>

namespace rigloop::testing {
namespace {

::testing::AssertionResult Compare(const Eigen::Ref<const Eigen::MatrixXd>& actual,
                                   const Eigen::Ref<const Eigen::MatrixXd>& expected,
                                   double rel_tol, double abs_tol, double floor) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    return ::testing::AssertionFailure()
           << "shape " << actual.rows() << "x" << actual.cols() << " != expected "
           << expected.rows() << "x" << expected.cols();
  }
  double worst_excess = 0.0;
  Eigen::Index wr = -1, wc = -1;
  for (Eigen::Index c = 0; c < actual.cols(); ++c) {
    for (Eigen::Index r = 0; r < actual.rows(); ++r) {
      const double tol = abs_tol + rel_tol * std::max(std::abs(expected(r, c)), floor);
      const double err = std::abs(actual(r, c) - expected(r, c));
      const double excess = std::isnan(err) ? INFINITY : err - tol;
      if (excess > worst_excess || (std::isinf(excess) && wr < 0)) {
        worst_excess = excess;
        wr = r;
        wc = c;
      }
    }
  }
  if (wr < 0) return ::testing::AssertionSuccess();
  std::ostringstream out;
  out.precision(12);
  out << "element (" << wr << "," << wc << "): actual " << actual(wr, wc) << " expected "
      << expected(wr, wc) << " (abs tol " << abs_tol << ", rel tol " << rel_tol << ")";
  return ::testing::AssertionFailure() << out.str();
}

}  // namespace

::testing::AssertionResult AllNearAbs(const Eigen::Ref<const Eigen::MatrixXd>& actual,
                                      const Eigen::Ref<const Eigen::MatrixXd>& expected,
                                      double abs_tol) {
  return Compare(actual, expected, 0.0, abs_tol, 0.0);
}

::testing::AssertionResult AllNearRel(const Eigen::Ref<const Eigen::MatrixXd>& actual,
                                      const Eigen::Ref<const Eigen::MatrixXd>& expected,
                                      double rel_tol, double floor) {
  return Compare(actual, expected, rel_tol, 0.0, floor);
}

}  // namespace rigloop::testing
