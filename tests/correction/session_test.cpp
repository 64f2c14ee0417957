// Tests of correction/correction_session: convergence on minimum- and non-minimum-phase fake
// plants with noise, roll-back and gain reduction with a wrong model, the stop rules, and
// save/restore. Plants are discrete transfer functions with seeded noise (fake_plant.hpp).
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/reference_synthesis.hpp"
#include "tests/correction/fake_plant.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::correction {
namespace {

using testing::FakeTfPlant;
using testing::MakeLoopPlant;

constexpr double kFs = 512.0;

Eigen::VectorXd Reference(double duration_s, std::uint64_t seed, double peak_m = 0.03) {
  RoadReferenceOptions o;
  o.duration_s = duration_s;
  o.sample_rate_hz = kFs;
  o.seed = seed;
  o.band_high_hz = 25.0;
  o.peak_displacement_m = peak_m;
  o.peak_velocity_m_s = 0.8;
  return SynthesizeRoadReference(o);
}

std::shared_ptr<const FrequencyDomainInverse> InverseOf(const FakeTfPlant& model_of, double gain,
                                                        Eigen::Index n) {
  return testing::InverseOf(model_of, gain, n, kFs);
}

ReplayFn PlayOn(FakeTfPlant& plant) {
  return [&plant](const PendingDrive& d) {
    return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
  };
}

// A model that differs from the plant: 5 % gain error and a slightly different resonance.
FakeTfPlant PerturbedModel(double nmp_zero = 0.0) {
  return MakeLoopPlant(kFs, 21.0, 0.45, 0.0, nmp_zero);
}

class SessionConverges : public ::testing::TestWithParam<double> {};

// Noise sigma 2 um on a 30 mm reference: floor ~0.02 %; 0.2 % must be reached, e_rel falling.
TEST_P(SessionConverges, OnAPlantWithNoise) {
  const double nmp_zero = GetParam();
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6, nmp_zero);
  const FakeTfPlant model = PerturbedModel(nmp_zero);
  const Eigen::VectorXd r = Reference(16.0, 11);
  CorrectionOptions options;
  options.max_iterations = 8;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(model, 1.05, r.size()));
  RunSession(session, PlayOn(plant));
  EXPECT_EQ(session.status(), SessionStatus::kConverged) << session.message();
  EXPECT_LE(session.best_error_percent(), 0.2);
  const auto& h = session.history();
  ASSERT_GE(h.size(), 2u);
  for (std::size_t k = 1; k < h.size(); ++k) {
    EXPECT_LT(h[k].metrics.rel_rms_error_percent, h[k - 1].metrics.rel_rms_error_percent) << k;
    EXPECT_FALSE(h[k].rolled_back);
  }
  EXPECT_TRUE(plant.violations().empty());
}

INSTANTIATE_TEST_SUITE_P(MinimumAndNonMinimumPhase, SessionConverges,
                         ::testing::Values(0.0, 1.6));

TEST(CorrectionSession, InitialDriveReferenceStartsFromTheRawReference) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  const Eigen::VectorXd r = Reference(8.0, 12);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(plant, 1.0, r.size()));
  Eigen::VectorXd tapered = r;
  ApplyCosineTaper(tapered, TaperSamples(options.safety.taper_s, kFs));
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.pending().drive_m, tapered, 1e-15));
  RunSession(session, PlayOn(plant));
  // u_0 = r on a 20 Hz loop leaves percent-level lag; the exact model then fixes it at once.
  ASSERT_GE(session.history().size(), 2u);
  EXPECT_GT(session.history()[0].metrics.rel_rms_error_percent, 1.0);
  EXPECT_EQ(session.status(), SessionStatus::kConverged);
}

// A model whose gain is a third of the truth: every correction is three times too large, so the
// first one makes things worse (|1 - 3| = 2). It must be rolled back with the gain halved
// (|1 - 1.5| = 0.5), and the session must end converged or diverged, never running away.
TEST(CorrectionSession, ModelAThirdOfTheGainRollsBackAndReducesTheGain) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(16.0, 13);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  options.max_iterations = 10;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(plant, 1.0 / 3.0, r.size()));
  RunSession(session, PlayOn(plant));
  const auto& h = session.history();
  int rollbacks = 0;
  for (const auto& rec : h) rollbacks += rec.rolled_back ? 1 : 0;
  EXPECT_GE(rollbacks, 1);
  EXPECT_TRUE(h[1].rolled_back);
  // halved, and (learned from the rolled-back replay) times learning.step_gain
  EXPECT_NEAR(h[2].gain, 0.5 * options.learning.step_gain, 1e-12);
  EXPECT_TRUE(session.status() == SessionStatus::kConverged ||
              session.status() == SessionStatus::kDiverged)
      << session.message();
  EXPECT_LE(plant.plays(), options.max_iterations + 1);
  EXPECT_LE(session.best_error_percent(), h[0].metrics.rel_rms_error_percent);
  for (const auto& rec : h) EXPECT_LE(rec.metrics.drive_peak_m, plant.limits().stroke_m);
  EXPECT_TRUE(plant.violations().empty());
}

// Without learning, a model of the wrong sign makes every correction worse: two roll-backs in a
// row end the session "diverged" and the best drive (u_0) is kept.
TEST(CorrectionSession, WrongSignModelEndsDivergedKeepingTheBestDrive) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(8.0, 14);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  options.learning.mode = LearningMode::kNone;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(plant, -1.0, r.size()));
  const Eigen::VectorXd u0 = session.pending().drive_m;
  RunSession(session, PlayOn(plant));
  EXPECT_EQ(session.status(), SessionStatus::kDiverged) << session.message();
  EXPECT_EQ(session.history().size(), 3u);  // u_0, two roll-backs
  EXPECT_EQ(session.state().best_index, 0);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.best_drive(), u0, 0.0));
  EXPECT_NEAR(session.state().gain, 0.25, 1e-12);
}

// With learning (the default) the rolled-back replay is itself a measurement of the rig: the
// learned response has the right sign where the drive change had energy, and the session
// recovers from the wrong-sign model instead of ending "diverged".
TEST(CorrectionSession, WrongSignModelRecoversWithLearning) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(8.0, 14);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  ASSERT_EQ(options.learning.mode, LearningMode::kSecant);
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(plant, -1.0, r.size()));
  RunSession(session, PlayOn(plant));
  EXPECT_EQ(session.status(), SessionStatus::kConverged) << session.message();
  EXPECT_TRUE(session.history()[1].rolled_back);  // the first correction, with the wrong sign
  EXPECT_GT(session.state().best_index, 0);
  EXPECT_LE(session.best_error_percent(), options.tolerance_percent);
  EXPECT_TRUE(plant.violations().empty());
}

TEST(CorrectionSession, StopsAtMaxIterations) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(8.0, 15);
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.stall_threshold = 0.0;
  options.max_iterations = 1;
  options.initial_drive = InitialDrive::kReference;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(PerturbedModel(), 1.0, r.size()));
  RunSession(session, PlayOn(plant));
  EXPECT_EQ(session.status(), SessionStatus::kMaxIterations) << session.message();
  EXPECT_EQ(plant.plays(), 2);
}

// With heavy measurement noise the error stops falling at the noise floor: stalled.
TEST(CorrectionSession, StallsAtTheNoiseFloor) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 3e-4);  // 0.3 mm noise on 30 mm
  const Eigen::VectorXd r = Reference(8.0, 16);
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.stall_threshold = 0.05;
  options.max_iterations = 10;
  options.gain = 0.5;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(PerturbedModel(), 1.05, r.size()));
  RunSession(session, PlayOn(plant));
  EXPECT_TRUE(session.status() == SessionStatus::kStalled ||
              session.status() == SessionStatus::kDiverged)
      << session.message();
  EXPECT_LT(plant.plays(), 11);
  // The floor: rms noise / rms reference over the window, in percent.
  const auto w = session.window();
  const double floor = 100.0 * 3e-4 / (r.segment(w.begin, w.size()).norm() / std::sqrt(w.size()));
  EXPECT_LT(session.best_error_percent(), 3.0 * floor);
  EXPECT_GT(session.best_error_percent(), 0.8 * floor);
}

// Saving after two iterations and resuming gives the same result as running straight through.
TEST(CorrectionSession, SavedStateResumesIdentically) {
  const Eigen::VectorXd r = Reference(8.0, 17);
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.max_iterations = 4;
  options.stall_threshold = 0.0;
  const FakeTfPlant model = PerturbedModel();
  FakeTfPlant straight_plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  CorrectionSession straight(r, kFs, straight_plant.limits(), options, InverseOf(model, 1.0, r.size()));
  RunSession(straight, PlayOn(straight_plant));

  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  auto first = std::make_unique<CorrectionSession>(r, kFs, plant.limits(), options,
                                                   InverseOf(model, 1.0, r.size()));
  for (int i = 0; i < 2; ++i) {
    const PendingDrive& d = first->pending();
    first->SubmitResponse(plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1));
  }
  const std::string saved = SerializeSessionState(first->state());
  first.reset();  // the "crash"
  CorrectionSession resumed =
      CorrectionSession::Resume(DeserializeSessionState(saved), InverseOf(model, 1.0, r.size()));
  RunSession(resumed, PlayOn(plant));
  EXPECT_EQ(resumed.status(), straight.status());
  ASSERT_EQ(resumed.history().size(), straight.history().size());
  for (std::size_t k = 0; k < resumed.history().size(); ++k) {
    EXPECT_NEAR(resumed.history()[k].metrics.rel_rms_error_percent,
                straight.history()[k].metrics.rel_rms_error_percent, 1e-9);
  }
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.best_drive(), straight.best_drive(), 1e-15));
}

// A damaged session_state.txt stating a huge vector length: the reader sized the vector from
// the count first (10^12 doubles, an 8 TB allocation) before finding the values missing.
TEST(SessionState, HugeStatedLengthIsTruncatedNotAllocated) {
  SessionState state;
  state.sample_rate_hz = 1024.0;
  state.reference_m = Eigen::VectorXd::Zero(3);
  std::string text = SerializeSessionState(state);
  const auto at = text.rfind("reference_m ");
  ASSERT_NE(at, std::string::npos);
  text = text.substr(0, at) + "reference_m 1000000000000\n0\n";
  try {
    DeserializeSessionState(text);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "session state: field 'reference_m': truncated");
  }
}

TEST(SessionState, MalformedTextIsRejectedNamingTheField) {
  EXPECT_THROW(DeserializeSessionState("nonsense"), std::invalid_argument);
  try {
    DeserializeSessionState("schema rigloop.correction_session/3\nsample_rate_hz abc\n");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample_rate_hz"), std::string::npos) << e.what();
  }
}

TEST(CorrectionSession, RejectsABadResponseWithoutChangingState) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  const Eigen::VectorXd r = Reference(4.0, 18);
  CorrectionSession session(r, kFs, plant.limits(), {}, InverseOf(plant, 1.0, r.size()));
  EXPECT_THROW(session.SubmitResponse(Eigen::VectorXd::Zero(r.size() - 1)), std::invalid_argument);
  Eigen::VectorXd nan_response = Eigen::VectorXd::Zero(r.size());
  nan_response[10] = std::nan("");
  EXPECT_THROW(session.SubmitResponse(nan_response), std::invalid_argument);
  EXPECT_TRUE(session.history().empty());
  EXPECT_EQ(session.pending().index, 0);
}

TEST(CorrectionSession, RefusesAReferenceBeyondTheLimitsNamingTheLimit) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  Eigen::VectorXd r = Reference(4.0, 19);
  const auto inverse = InverseOf(plant, 1.0, r.size());
  core::RigLimits tight = plant.limits();
  tight.stroke_m = 0.5 * r.cwiseAbs().maxCoeff();
  try {
    CorrectionSession session(r, kFs, tight, {}, inverse);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reference refused: stroke"), std::string::npos) << e.what();
  }
  tight = plant.limits();
  tight.velocity_m_s = 0.5;  // the reference peaks at 0.8 m/s
  try {
    CorrectionSession session(r, kFs, tight, {}, inverse);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("velocity"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rigloop::correction
