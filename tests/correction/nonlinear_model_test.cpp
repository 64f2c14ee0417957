// Tests of correction/nonlinear_model: the fit recovers the parameters of a synthetic plant of
// the model's form, the model iterations make such a plant follow the reference where the linear
// correction does not, and a session that corrects with the model resumes bit for bit.
#include "correction/nonlinear_model.hpp"

#include <cmath>
#include <complex>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"
#include "tests/correction/band_noise.hpp"
#include "tests/correction/fake_plant.hpp"

namespace rigloop::correction {
namespace {

using testing::FakeTfPlant;
using testing::MakeLoopPlant;

constexpr double kFs = 512.0;
constexpr Eigen::Index kN = 8 * 512;

Eigen::VectorXd BandNoise(std::uint64_t seed, double high_hz, double rms_m,
                          const FrequencyDomainInverse& inv) {
  return testing::BandNoise(seed, high_hz, rms_m, inv, kFs);
}

// A friction-like plant of the model's form: y = G u + N(u) with a sign-like term of the linear
// response's velocity (4 um), an orifice term through G and a viscous term one sample late.
Eigen::VectorXd TrueTheta(int taps) {
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(NonlinearModel::Parameters(taps));
  const int per = 2 * taps + 1;
  auto at = [&](int branch, int regressor, int m) { return (branch * 5 + regressor) * per + m + taps; };
  theta[at(0, 2, 0)] = -4e-6;                       // direct, tanh(v / v_1)
  theta[at(1, 4, 0)] = -4e-3;                       // through G, |v| v
  theta[at(0, 1, taps > 0 ? 1 : 0)] = -5e-5;        // direct, v (one sample late)
  theta[at(1, 0, 0)] = 0.02;                        // through G, y_Q
  return theta;
}

EvaluationWindow Window() { return WindowWithoutTaper(kN, TaperSamples(0.5, kFs)); }

double RelPercent(const Eigen::VectorXd& e, const Eigen::VectorXd& r) {
  const EvaluationWindow w = Window();
  return 100.0 * e.segment(w.begin, w.size()).norm() / r.segment(w.begin, w.size()).norm();
}

// The sessions of these tests: no tolerance or stall stop, the reference as iteration 0's drive,
// no learning from the replays (so what corrects is the model or the plain inverse), and a small
// ridge for the noise-free replays.
CorrectionOptions ModelSessionOptions(int max_iterations, LearningOrigin use) {
  CorrectionOptions o;
  o.tolerance_percent = 0.0;
  o.stall_threshold = 0.0;
  o.max_iterations = max_iterations;
  o.initial_drive = InitialDrive::kReference;
  o.safety.taper_s = 0.5;
  o.learning.mode = LearningMode::kNone;
  o.nonlinear.use = use;
  o.nonlinear.ridge = 1e-6;
  return o;
}

class NonlinearModelTest : public ::testing::Test {
 protected:
  FakeTfPlant plant_ = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  std::shared_ptr<const FrequencyDomainInverse> inverse_ = testing::InverseOf(plant_, 1.0, kN, kFs);
};

// Without taps (10 parameters) the fit of a noise-free replay of a plant of the model's form
// returns its parameters to 1e-6 of the largest; the sums of two replays give the same.
TEST_F(NonlinearModelTest, FitRecoversTheParametersOfAPlantOfItsForm) {
  NonlinearModelOptions options;
  options.taps = 0;
  options.ridge = 0.0;
  const Eigen::VectorXd truth = TrueTheta(0);
  const NonlinearModel plant(*inverse_, options, truth);
  NonlinearSums sums;
  for (std::uint64_t seed : {3u, 4u}) {
    const Eigen::VectorXd u = BandNoise(seed, 30.0, 1e-3, *inverse_);
    const Eigen::VectorXd y = plant.Simulate(u);
    NonlinearModel::AddReplay(*inverse_, options, Window(), u, y, &sums);
  }
  EXPECT_EQ(sums.replays, 2);
  const NonlinearModel fitted = NonlinearModel::Fit(*inverse_, options, sums);
  const double scale = truth.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR(fitted.theta()[i], truth[i], 1e-6 * scale) << "parameter " << i;
  }
}

// With taps (90 parameters, neighbouring shifts nearly collinear) the fitted branch predicts the
// plant's N(y) to 1e-3 of its size on a replay it was not fitted to (measured: 1.5e-4).
TEST_F(NonlinearModelTest, FitWithTapsPredictsTheBranch) {
  NonlinearModelOptions options;
  options.ridge = 1e-6;  // noise-free data: the default ridge is for measured replays
  const NonlinearModel plant(*inverse_, options, TrueTheta(options.taps));
  NonlinearSums sums;
  const Eigen::VectorXd u = BandNoise(5, 30.0, 1e-3, *inverse_);
  NonlinearModel::AddReplay(*inverse_, options, Window(), u, plant.Simulate(u), &sums);
  const NonlinearModel fitted = NonlinearModel::Fit(*inverse_, options, sums);
  const Eigen::VectorXd u_other = BandNoise(6, 30.0, 1e-3, *inverse_);
  const Eigen::VectorXd truth = plant.Branch(u_other);
  EXPECT_LT((fitted.Branch(u_other) - truth).norm(), 1e-3 * truth.norm());
}

// The model iterations on a plant exactly of the model's form: from the replay of u = r (e_rel
// 119 %, mostly G's own), one drive leaves less than 5 % of what the linear correction from the
// same replay (Q[u_b + L T(e_b)]) leaves (measured: 0.23 % against 13.0 %), and the model
// predicted its error within half of it.
TEST_F(NonlinearModelTest, DriveMakesAPlantOfItsFormFollowTheReference) {
  NonlinearModelOptions options;
  options.ridge = 1e-6;
  options.iterations = 30;
  const NonlinearModel plant(*inverse_, options, TrueTheta(options.taps));
  const Eigen::VectorXd r = BandNoise(9, 25.0, 1e-3, *inverse_);
  const Eigen::VectorXd y_b = plant.Simulate(r);
  const Eigen::Index taper = TaperSamples(0.5, kFs);
  const ModelDriveResult result = plant.Drive(*inverse_, r, r, y_b, Window(), taper);
  ASSERT_EQ(result.drive_step.size(), kN);
  EXPECT_GT(result.iterations, 1);
  const Eigen::VectorXcd q = inverse_->robustness_filter().cast<std::complex<double>>();
  const Eigen::VectorXd u = FilterOnGrid(r + result.drive_step, q, inverse_->grid().fft_length);
  const double before = RelPercent(r - y_b, r);
  const double after = RelPercent(r - plant.Simulate(u), r);
  Eigen::VectorXd e_b = r - y_b;
  ApplyCosineTaper(e_b, taper);
  const double linear = RelPercent(r - plant.Simulate(inverse_->Update(r, e_b, 1.0)), r);
  std::printf("e_rel %.4f %% -> model drive %.4f %% (predicted %.4f %%, %d iterations), linear "
              "correction %.4f %%\n",
              before, after, result.predicted_error_percent, result.iterations, linear);
  EXPECT_LT(linear, before);
  EXPECT_LT(after, 0.05 * linear);
  EXPECT_LT(result.predicted_error_percent, result.linear_error_percent);
  EXPECT_NEAR(result.predicted_error_percent, after, 0.5 * after + 1e-3 * before);
}

// A linear model (theta = 0): the first iterate is the plain correction L T(e_b).
TEST_F(NonlinearModelTest, ALinearModelGivesThePlainCorrection) {
  NonlinearModelOptions options;
  options.iterations = 1;
  const NonlinearModel model(*inverse_, options,
                             Eigen::VectorXd::Zero(NonlinearModel::Parameters(options.taps)));
  const Eigen::VectorXd r = BandNoise(11, 25.0, 1e-3, *inverse_);
  const Eigen::VectorXd y_b = 0.8 * r;
  const Eigen::Index taper = TaperSamples(0.5, kFs);
  const ModelDriveResult result = model.Drive(*inverse_, r, r, y_b, Window(), taper);
  Eigen::VectorXd e = r - y_b;
  ApplyCosineTaper(e, taper);
  const Eigen::VectorXd plain = inverse_->ApplyInverse(e);
  EXPECT_LT((result.drive_step - plain).norm(), 1e-12 * plain.norm());
}

TEST(NonlinearModelOptions, ValidateNamesTheField) {
  std::string error;
  NonlinearModelOptions o;
  EXPECT_TRUE(o.Validate(&error));
  o.taps = -1;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "nonlinear.taps must lie in [0, 32]");
  o = {};
  o.step_gain = 0.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_EQ(error, "nonlinear.step_gain must lie in (0, 1]");
  EXPECT_EQ(NonlinearLinearPartFromString("learned"), NonlinearLinearPart::kLearned);
  EXPECT_THROW(NonlinearLinearPartFromString("tangent"), std::invalid_argument);
}

TEST_F(NonlinearModelTest, BadInputThrows) {
  NonlinearModelOptions options;
  NonlinearSums sums;
  EXPECT_THROW(NonlinearModel::Fit(*inverse_, options, sums), std::invalid_argument);
  const Eigen::VectorXd short_record = Eigen::VectorXd::Zero(kN - 1);
  const Eigen::VectorXd ok = Eigen::VectorXd::Zero(kN);
  EXPECT_THROW(NonlinearModel::AddReplay(*inverse_, options, Window(), short_record, ok, &sums),
               std::invalid_argument);
  Eigen::VectorXd nan = ok;
  nan[3] = std::nan("");
  EXPECT_THROW(NonlinearModel::AddReplay(*inverse_, options, Window(), ok, nan, &sums),
               std::invalid_argument);
  EXPECT_TRUE(sums.empty());
  NonlinearModel::AddReplay(*inverse_, options, Window(), ok, ok, &sums);
  NonlinearModelOptions other = options;
  other.taps = 1;
  EXPECT_THROW(NonlinearModel::AddReplay(*inverse_, other, Window(), ok, ok, &sums),
               std::invalid_argument);
  EXPECT_THROW(NonlinearModel(*inverse_, options, Eigen::VectorXd::Zero(3)), std::invalid_argument);
}

// A session correcting with the nonlinear model on a plant of the model's form (noise-free): the
// model fitted to iteration 0 alone leaves at iteration 1 less than 5 % of what the session
// without it (learning none) leaves (measured: 0.23 % against 12.0 %). Stopped after iteration 1 and resumed
// from its text, it offers the same drive bit for bit.
TEST_F(NonlinearModelTest, ASessionCorrectsWithTheModelAndResumesBitForBit) {
  NonlinearModelOptions nl;
  const NonlinearModel plant(*inverse_, nl, TrueTheta(nl.taps));
  const Eigen::VectorXd r = BandNoise(13, 25.0, 1e-3, *inverse_);
  core::RigLimits limits;
  limits.stroke_m = 0.05;
  limits.velocity_m_s = 1.0;
  auto run = [&](bool with_model, int iterations) {
    const CorrectionOptions o =
        ModelSessionOptions(iterations, with_model ? LearningOrigin::kAlways : LearningOrigin::kNone);
    CorrectionSession s(r, kFs, limits, o, inverse_);
    RunSession(s, [&](const PendingDrive& d) { return plant.Simulate(d.drive_m); });
    return s;
  };
  const CorrectionSession linear = run(false, 1);
  const CorrectionSession model = run(true, 1);
  const double e0 = model.history()[0].metrics.rel_rms_error_percent;
  const double e1 = model.history()[1].metrics.rel_rms_error_percent;
  std::printf("iteration 0 %.4f %%, iteration 1 with the model %.4f %%, without %.4f %%\n", e0, e1,
              linear.history()[1].metrics.rel_rms_error_percent);
  EXPECT_LT(e1, 0.05 * linear.history()[1].metrics.rel_rms_error_percent);
  EXPECT_LT(linear.history()[1].metrics.rel_rms_error_percent, e0);

  // Resume: iteration 1 submitted, the session saved and restored, the same next drive.
  CorrectionSession s(r, kFs, limits, ModelSessionOptions(4, LearningOrigin::kAlways), inverse_);
  for (int k = 0; k < 2; ++k) s.SubmitResponse(plant.Simulate(s.pending().drive_m));
  ASSERT_FALSE(s.done());
  EXPECT_EQ(s.state().nonlinear_sums.replays, 2);
  const SessionState saved = DeserializeSessionState(SerializeSessionState(s.state()));
  CorrectionSession resumed = CorrectionSession::Resume(saved, inverse_);
  ASSERT_EQ(resumed.pending().drive_m.size(), s.pending().drive_m.size());
  EXPECT_EQ((resumed.pending().drive_m - s.pending().drive_m).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(SerializeSessionState(resumed.state()), SerializeSessionState(s.state()));
}

// nonlinear.corrections 1: the first correction from the model, the next from the inverse (here
// learning none): iteration 1 the same as with every correction from the model, iteration 2 the
// plain correction's. nonlinear.use drifting on this steady reference (band noise): no model.
TEST_F(NonlinearModelTest, CorrectionsAndTheDriftRuleSayWhichCorrectionsUseTheModel) {
  const NonlinearModel plant(*inverse_, NonlinearModelOptions{}, TrueTheta(4));
  const Eigen::VectorXd r = BandNoise(17, 25.0, 1e-3, *inverse_);
  core::RigLimits limits;
  limits.stroke_m = 0.05;
  limits.velocity_m_s = 1.0;
  auto run = [&](LearningOrigin use, int corrections) {
    CorrectionOptions o = ModelSessionOptions(2, use);
    o.max_consecutive_rollbacks = 3;
    o.nonlinear.corrections = corrections;
    CorrectionSession s(r, kFs, limits, o, inverse_);
    std::vector<Eigen::VectorXd> drives;
    RunSession(s, [&](const PendingDrive& d) {
      drives.push_back(d.drive_m);
      return plant.Simulate(d.drive_m);
    });
    return drives;
  };
  const auto all = run(LearningOrigin::kAlways, 0);
  const auto first = run(LearningOrigin::kAlways, 1);
  const auto none = run(LearningOrigin::kNone, 0);
  const auto drifting = run(LearningOrigin::kDrifting, 0);
  ASSERT_EQ(all.size(), 3u);
  ASSERT_EQ(first.size(), 3u);
  ASSERT_EQ(none.size(), 3u);
  ASSERT_EQ(drifting.size(), 3u);
  EXPECT_EQ((first[1] - all[1]).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT((first[1] - none[1]).norm(), 1e-3 * none[1].norm());
  EXPECT_GT((first[2] - all[2]).norm(), 1e-4 * all[2].norm());
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ((drifting[k] - none[k]).cwiseAbs().maxCoeff(), 0.0) << "drive " << k;
  }
}

}  // namespace
}  // namespace rigloop::correction
