// Model selection (core/model_selection): every family of the registry fits a known system and
// gives its G; candidates are ranked by validation simulation fit; a bad spec is refused before
// anything is fitted; an estimator failure is a result, not an exception. Data simulated from a
// known OE system with seeded white input and noise.
#include "core/model_selection.hpp"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/polynomial_model.hpp"

namespace rigloop::core {
namespace {

// y = B/F u + e: F = 1 - 1.5 q^-1 + 0.7 q^-2 (a resonance), B = q^-1 (1 + 0.5 q^-1).
PolynomialModel Truth() {
  Eigen::VectorXd one = Eigen::VectorXd::Ones(1), b(2), f(3);
  b << 1.0, 0.5;
  f << 1.0, -1.5, 0.7;
  return PolynomialModel::Siso(one, b, one, one, f, 1, 1e-3);
}

IoData Simulate(Eigen::Index n, double noise_std, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd u(n), e(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    u(t) = normal(rng);
    e(t) = noise_std * normal(rng);
  }
  return IoData::Siso(u, Truth().Simulate(u) + e, 1e-3);
}

Eigen::VectorXcd G(const LinearDynamics& g, const Eigen::VectorXd& omega) {
  if (g.polynomial) return g.polynomial->FrequencyResponseG(omega);
  return g.state_space->FrequencyResponseG(omega);
}

class ModelSelectionTest : public ::testing::Test {
 protected:
  const IoData data_ = Simulate(3000, 0.1, 7);
  const IoData estimation_ = data_.Range(0, 2000);
  const IoData validation_ = data_.Range(2000, 3000);
};

// Each family, at orders that contain the truth, reproduces its G within 3 % at three
// frequencies below and around the resonance (|G| up to about 7): the families are fitted, not
// merely parsed, on one path.
TEST_F(ModelSelectionTest, EveryFamilyFitsAndGivesItsDynamics) {
  Eigen::VectorXd omega(3);
  omega << 0.05, 0.3, 0.6;  // rad/sample
  const Eigen::VectorXcd truth = Truth().FrequencyResponseG(omega);
  const std::vector<std::string> specs = {"arx:8,8,1", "iv4:2,2,1",   "armax:2,2,2,1",
                                          "ararx:2,2,1,1", "oe:2,2,1", "bj:2,1,1,2,1",
                                          "pem:0,2,1,1,2,1", "ss:2", "ssest:2",
                                          "hw:2,2,1"};
  const ModelSelection selection = SelectModel(specs, estimation_, validation_);
  ASSERT_EQ(selection.candidates.size(), specs.size());
  for (const CandidateFit& c : selection.candidates) {
    ASSERT_FALSE(c.failed) << c.spec.text << ": " << c.failure;
    EXPECT_GT(c.validation.simulation, 90.0) << c.spec.text;
    const Eigen::VectorXcd g = G(c.model->Dynamics(), omega);
    for (Eigen::Index k = 0; k < omega.size(); ++k) {
      EXPECT_LT(std::abs(g(k) - truth(k)), 0.03 * std::abs(truth(k)))
          << c.spec.text << " at omega " << omega(k);
    }
  }
}

// The ranking is by validation simulation fit, best first, and the chosen model is the first.
TEST_F(ModelSelectionTest, RanksByValidationSimulationFit) {
  const ModelSelection selection =
      SelectModel({"arx:1,1,1", "oe:2,2,1", "arx:2,2,1"}, estimation_, validation_);
  ASSERT_EQ(selection.ranking.size(), 3u);
  EXPECT_EQ(selection.chosen, 1);  // the true structure
  EXPECT_EQ(selection.ranking.front(), 1u);
  EXPECT_EQ(selection.ranking.back(), 0u);  // first order cannot hold the resonance
  for (std::size_t k = 1; k < selection.ranking.size(); ++k) {
    EXPECT_GE(selection.candidates[selection.ranking[k - 1]].validation.simulation,
              selection.candidates[selection.ranking[k]].validation.simulation);
  }
}

// A spec that the data cannot support is refused before any candidate is fitted, naming it.
TEST_F(ModelSelectionTest, BadSpecIsRefusedBeforeAnythingIsFitted) {
  int fitted = 0;
  ModelSelectionOptions options;
  options.on_fitted = [&fitted](const CandidateFit&) { ++fitted; };
  try {
    SelectModel({"arx:2,2,1", "arx:900,900,1"}, estimation_, validation_, options);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("arx:900,900,1"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fitted, 0);
}

// A constant input passes the spec check (it depends on the data's values, not its shape) and
// makes the estimator throw: the candidate is failed with the message, the selection chooses
// nothing, and no exception escapes.
TEST_F(ModelSelectionTest, EstimatorFailureIsAResult) {
  const IoData constant = IoData::Siso(Eigen::VectorXd::Ones(500), data_.output(0).head(500), 1e-3);
  const ModelSelection selection = SelectModel({"oe:2,2,1"}, constant, constant);
  ASSERT_EQ(selection.candidates.size(), 1u);
  EXPECT_TRUE(selection.candidates[0].failed);
  EXPECT_FALSE(selection.candidates[0].failure.empty());
  EXPECT_EQ(selection.candidates[0].StatusText(), "failed");
  EXPECT_EQ(selection.chosen, -1);
}

// Scoring from rest is never better than scoring from the fitted initial state on a validation
// segment that starts mid-record (the estimated state removes the start-up transient).
TEST_F(ModelSelectionTest, EstimatedInitialStateScoresAtLeastAsWellAsRest) {
  ModelSelectionOptions from_rest;
  from_rest.scoring = InitialState::kZero;
  const ModelSelection rest = SelectModel({"oe:2,2,1"}, estimation_, validation_, from_rest);
  const ModelSelection fitted = SelectModel({"oe:2,2,1"}, estimation_, validation_);
  EXPECT_GE(fitted.candidates[0].validation.simulation + 1e-9,
            rest.candidates[0].validation.simulation);
  EXPECT_LT(fitted.candidates[0].validation.simulation - rest.candidates[0].validation.simulation,
            5.0);
}

}  // namespace
}  // namespace rigloop::core
