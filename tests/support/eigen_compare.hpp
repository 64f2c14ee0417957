// The one Eigen comparison helper of the test suite: explicit absolute or relative tolerances,
// never exact equality on doubles.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

namespace rigloop::testing {

// Passes when |actual - expected| <= abs_tol elementwise. Reports the worst element.
::testing::AssertionResult AllNearAbs(const Eigen::Ref<const Eigen::MatrixXd>& actual,
                                      const Eigen::Ref<const Eigen::MatrixXd>& expected,
                                      double abs_tol);

// Passes when |actual - expected| <= rel_tol * max(|expected|, floor) elementwise.
::testing::AssertionResult AllNearRel(const Eigen::Ref<const Eigen::MatrixXd>& actual,
                                      const Eigen::Ref<const Eigen::MatrixXd>& expected,
                                      double rel_tol, double floor = 0.0);

}  // namespace rigloop::testing
