// Tests of correction/correction_session: convergence on minimum- and non-minimum-phase fake
// plants with noise, roll-back and gain reduction with a wrong model, the stop rules, and
// save/restore. Plants are discrete transfer functions with seeded noise (fake_plant.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "correction/correction_session.hpp"
#include "correction/measured_step.hpp"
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
// row end the session "diverged" and the best drive (u_0) is kept. The noise floor is known (as
// the simulated rig announces it), so errors of tens of percent are no scatter and u_0 is not
// replayed (RealDivergenceStillDiverges has the same on a scattering rig).
TEST(CorrectionSession, WrongSignModelEndsDivergedKeepingTheBestDrive) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(8.0, 14);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  options.learning.mode = LearningMode::kNone;
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(plant, -1.0, r.size()));
  const auto w = session.window();
  session.SetNoiseFloor(100.0 * 2e-6 / (r.segment(w.begin, w.size()).norm() / std::sqrt(w.size())));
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
  // at_floor: the error stopped falling within the scatter the repeats of the best measure.
  EXPECT_TRUE(session.status() == SessionStatus::kStalled ||
              session.status() == SessionStatus::kDiverged ||
              session.status() == SessionStatus::kAtFloor)
      << session.message();
  EXPECT_LT(plant.plays(), 11 + options.floor_replays);
  // The floor: rms noise / rms reference over the window, in percent.
  const auto w = session.window();
  const double floor = 100.0 * 3e-4 / (r.segment(w.begin, w.size()).norm() / std::sqrt(w.size()));
  EXPECT_LT(session.best_error_percent(), 3.0 * floor);
  EXPECT_GT(session.best_error_percent(), 0.8 * floor);
}

// Saving after two iterations and resuming gives the same result as running straight through.
TEST(CorrectionSession, SavedStateResumesIdentically) {
  const Eigen::VectorXd r = Reference(8.0, 17);
  const FakeTfPlant model = PerturbedModel();
  // learning.origin always: saved right after iteration 0 the origin pair is the only one, and
  // the resumed session must take origin_step_gain for the first correction as the uninterrupted.
  // learning.frames always: the frames' sums are saved and restored as well (schema /6).
  for (LearningOrigin origin : {LearningOrigin::kDrifting, LearningOrigin::kAlways}) {
    for (int played : {1, 2}) {
     for (LearningOrigin frames : {LearningOrigin::kNone, LearningOrigin::kAlways}) {
      CorrectionOptions options;
      options.tolerance_percent = 0.0;
      options.max_iterations = 4;
      options.stall_threshold = 0.0;
      options.learning.origin = origin;
      options.learning.origin_step_gain = 0.8;
      options.learning.frames = frames;
      FakeTfPlant straight_plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
      CorrectionSession straight(r, kFs, straight_plant.limits(), options,
                                 InverseOf(model, 1.0, r.size()));
      RunSession(straight, PlayOn(straight_plant));

      FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
      auto first = std::make_unique<CorrectionSession>(r, kFs, plant.limits(), options,
                                                       InverseOf(model, 1.0, r.size()));
      for (int i = 0; i < played; ++i) {
        const PendingDrive& d = first->pending();
        first->SubmitResponse(plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1));
      }
      const std::string saved = SerializeSessionState(first->state());
      first.reset();  // the "crash"
      CorrectionSession resumed = CorrectionSession::Resume(DeserializeSessionState(saved),
                                                            InverseOf(model, 1.0, r.size()));
      RunSession(resumed, PlayOn(plant));
      SCOPED_TRACE(ToString(origin) + ", frames " + ToString(frames) + ", saved after " +
                   std::to_string(played) + " replays");
      if (frames == LearningOrigin::kAlways) {
        EXPECT_FALSE(resumed.state().learned_frames.empty());
      }
      EXPECT_EQ(resumed.status(), straight.status());
      ASSERT_EQ(resumed.history().size(), straight.history().size());
      for (std::size_t k = 0; k < resumed.history().size(); ++k) {
        EXPECT_NEAR(resumed.history()[k].metrics.rel_rms_error_percent,
                    straight.history()[k].metrics.rel_rms_error_percent, 1e-9);
        EXPECT_EQ(resumed.history()[k].gain, straight.history()[k].gain);
      }
      EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.best_drive(), straight.best_drive(), 1e-15));
      if (origin == LearningOrigin::kAlways) {
        ASSERT_GE(straight.history().size(), 2u);
        EXPECT_NEAR(straight.history()[1].gain, 0.8, 1e-15);
      }
     }
    }
  }
}

// A pair learned from outside the iteration (the campaign's replay around the trajectory,
// identification.trajectory: pair): refused before iteration 0, added without counting as a
// correction's pair (the first correction keeps origin_step_gain), the pending drive recomputed
// with it, and kept across a save and resume.
TEST(CorrectionSession, LearnsAPairFromOutsideTheIteration) {
  const Eigen::VectorXd r = Reference(8.0, 17);
  const FakeTfPlant model = PerturbedModel();
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.max_iterations = 3;
  options.stall_threshold = 0.0;
  options.learning.origin = LearningOrigin::kAlways;
  options.learning.origin_step_gain = 0.8;
  options.learning.frames = LearningOrigin::kAlways;
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(model, 1.0, r.size()));
  const Eigen::VectorXd e = 1e-4 * Eigen::VectorXd::LinSpaced(r.size(), 0.0, 400.0).array().sin().matrix();
  EXPECT_THROW(session.LearnPair(e, e), std::logic_error);
  const Eigen::VectorXd u0 = session.pending().drive_m;
  const Eigen::VectorXd y0 = plant.Play(u0, 1);
  session.SubmitResponse(y0);
  const Eigen::VectorXd before = session.pending().drive_m;
  session.LearnPair(e, plant.Play(u0 + e, 2) - y0);
  EXPECT_EQ(session.state().outside_pairs, 1);
  EXPECT_EQ(session.state().learned.pairs, 2);
  EXPECT_NEAR(session.pending().gain, 0.8, 1e-15);  // still the origin's step
  EXPECT_GT((session.pending().drive_m - before).norm(), 0.0);
  const SessionState saved = DeserializeSessionState(SerializeSessionState(session.state()));
  EXPECT_EQ(saved.outside_pairs, 1);
  ASSERT_EQ(saved.learned_frames.size(), session.state().learned_frames.size());
  CorrectionSession resumed = CorrectionSession::Resume(saved, InverseOf(model, 1.0, r.size()));
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  const Eigen::VectorXd y1 = plant.Play(session.pending().drive_m, 3);
  session.SubmitResponse(y1);
  resumed.SubmitResponse(y1);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  EXPECT_NEAR(session.pending().gain, session.state().gain * 0.7, 1e-15);  // step_gain
}

// The band widened after iteration 0 (the campaign's band that follows the error): the pending
// correction is recomputed with L and Q to the new edge (content up to it, none beyond the new
// stop), the state keeps the band, and a session resumed with the narrow inverse widens it the
// same way (the same pending drive, bit for bit). Narrower bands and a band whose Q would stop
// beyond fs/2 are refused.
TEST(CorrectionSession, WidensItsBandAndKeepsItAcrossAResume) {
  const Eigen::VectorXd r = Reference(8.0, 19);
  const FakeTfPlant model = PerturbedModel();
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.max_iterations = 3;
  options.stall_threshold = 0.0;
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(model, 1.0, r.size()));
  EXPECT_EQ(session.state().band_high_hz, 0.0);
  const Eigen::VectorXd y0 = plant.Play(session.pending().drive_m, 1);
  session.SubmitResponse(y0);
  const Eigen::VectorXd before = session.pending().drive_m;
  EXPECT_THROW(session.WidenBand(30.0), std::invalid_argument);
  EXPECT_THROW(session.WidenBand(250.0), std::invalid_argument);  // stop 290 Hz > fs/2
  EXPECT_EQ(session.state().band_high_hz, 0.0);
  session.WidenBand(100.0);
  EXPECT_EQ(session.state().band_high_hz, 100.0);
  EXPECT_EQ(session.inverse().options().band_high_hz, 100.0);
  EXPECT_NEAR(session.inverse().StopFrequencyHz(), 140.0, 1e-12);
  EXPECT_GT((session.pending().drive_m - before).norm(), 1e-3 * before.norm());
  const SessionState saved = DeserializeSessionState(SerializeSessionState(session.state()));
  EXPECT_EQ(saved.band_high_hz, 100.0);
  CorrectionSession resumed = CorrectionSession::Resume(saved, InverseOf(model, 1.0, r.size()));
  EXPECT_EQ(resumed.inverse().options().band_high_hz, 100.0);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  const Eigen::VectorXd y1 = plant.Play(session.pending().drive_m, 2);
  session.SubmitResponse(y1);
  resumed.SubmitResponse(y1);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  // A refitted model (update_model) replacing the inverse is inverted on the widened band too.
  session.ReplaceInverse(InverseOf(PerturbedModel(), 1.0, r.size()));
  EXPECT_EQ(session.inverse().options().band_high_hz, 100.0);
  EXPECT_NEAR(session.inverse().StopFrequencyHz(), 140.0, 1e-12);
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
    DeserializeSessionState("schema rigloop.correction_session/10\nsample_rate_hz abc\n");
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

// ---- the replay scatter (docs/correction.md, "Stopping at the floor") -------------------------

// A rig whose replays of one drive differ as a lab rig's do: the fake plant's white transducer
// noise (2 um) plus, per replay, a seeded slow disturbance asynchronous to the drive, a supply
// drift (a level and a slope, each N(0, 1) x 5 um) and a 1.3 Hz pickup of random phase (4 um):
// few degrees of freedom per replay, so single replays' e_rel scatter (the white noise alone
// barely makes them scatter over thousands of samples).
class ScatteringRig {
 public:
  explicit ScatteringRig(std::uint64_t seed)
      : plant_(MakeLoopPlant(kFs, 20.0, 0.4, 2e-6)), seed_(seed) {}
  Eigen::VectorXd Play(const Eigen::VectorXd& u, std::uint64_t stream) {
    Eigen::VectorXd y = plant_.Play(u, stream);
    std::mt19937_64 rng(seed_ * 1000003ULL + stream);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::uniform_real_distribution<double> phase(0.0, 2.0 * 3.14159265358979323846);
    const double level = 5e-6 * normal(rng), slope = 5e-6 * normal(rng), phi = phase(rng);
    const double n = static_cast<double>(y.size());
    for (Eigen::Index i = 0; i < y.size(); ++i) {
      const double t = static_cast<double>(i) / kFs;
      y[i] += level + slope * (static_cast<double>(i) / n - 0.5) +
              4e-6 * std::sin(2.0 * 3.14159265358979323846 * 1.3 * t + phi);
    }
    return y;
  }
  const FakeTfPlant& plant() const { return plant_; }
  int plays() const { return plant_.plays(); }

 private:
  FakeTfPlant plant_;
  std::uint64_t seed_;
};

ReplayFn PlayOn(ScatteringRig& rig) {
  return [&rig](const PendingDrive& d) {
    return rig.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
  };
}

// The white transducer noise's floor, 100 sigma / rms(r) over the window: what a campaign
// gives the session as the rig's noise floor.
double WhiteFloorPercent(const CorrectionSession& session, const Eigen::VectorXd& r) {
  const auto w = session.window();
  return 100.0 * 2e-6 / (r.segment(w.begin, w.size()).norm() / std::sqrt(w.size()));
}

// The non-repeating floor of a drive measured as disturbed_rig_test does, from 12 fresh replays
// (streams no session uses): floor_nr^2 = mean over pairs of ||y_a - y_b||^2 / (2 ||r||^2), and
// the drive's e_rel as the rms over the replays.
struct Fresh {
  double floor_percent = 0.0, e_rel_percent = 0.0;
};
Fresh MeasureFresh(ScatteringRig& rig, const Eigen::VectorXd& r, const Eigen::VectorXd& drive,
                   const EvaluationWindow& w) {
  std::vector<Eigen::VectorXd> ys;
  double e2 = 0.0;
  for (int k = 0; k < 12; ++k) {
    ys.push_back(rig.Play(drive, 5000 + static_cast<std::uint64_t>(k)));
    const double e = ComputeMetrics(r, ys.back(), drive, w).rel_rms_error_percent;
    e2 += e * e / 12.0;
  }
  const double r2 = r.segment(w.begin, w.size()).squaredNorm();
  double f2 = 0.0;
  int pairs = 0;
  for (std::size_t a = 0; a < ys.size(); ++a) {
    for (std::size_t b = a + 1; b < ys.size(); ++b) {
      f2 += 0.5 * (ys[a] - ys[b]).segment(w.begin, w.size()).squaredNorm() / r2;
      ++pairs;
    }
  }
  return {100.0 * std::sqrt(f2 / pairs), std::sqrt(e2)};
}

void PrintHistory(const char* name, const CorrectionSession& session) {
  std::printf("%s: %s\n", name, session.message().c_str());
  for (const auto& rec : session.history()) {
    std::printf("  iteration %d: e_rel %.4f %%, gain %.3f%s%s%s\n", rec.index,
                rec.metrics.rel_rms_error_percent, rec.gain, rec.rolled_back ? ", rolled back" : "",
                rec.within_scatter ? ", within the scatter" : "", rec.repeat ? ", repeat" : "");
  }
}

CorrectionOptions FloorRun() {
  CorrectionOptions options;
  options.tolerance_percent = 0.0;  // run to the floor
  options.stall_threshold = 0.0;
  options.max_iterations = 16;
  return options;
}

// The old rule (scatter_band 0: every iteration not better than the best single replay is
// rolled back) reads the scatter as divergence on this rig: every one of 8 disturbance seeds
// ends "diverged". The band ends the same runs within the scatter: at the floor, or stalled
// when the kept drive's e_rel is above 1.5x the floor its replays measure; never diverged.
TEST(SessionScatter, ReplayScatterEndsAtTheFloorNotDiverged) {
  const Eigen::VectorXd r = Reference(16.0, 21);
  int at_floor = 0;
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u, 7u, 8u}) {
    SCOPED_TRACE("disturbance seed " + std::to_string(seed));
    ScatteringRig old_rig(seed);
    CorrectionOptions old_rule = FloorRun();
    old_rule.scatter_band = 0.0;
    CorrectionSession old_session(r, kFs, old_rig.plant().limits(), old_rule,
                                  InverseOf(PerturbedModel(), 1.0, r.size()));
    old_session.SetNoiseFloor(WhiteFloorPercent(old_session, r));
    RunSession(old_session, PlayOn(old_rig));
    PrintHistory("old rule", old_session);
    EXPECT_EQ(old_session.status(), SessionStatus::kDiverged) << old_session.message();

    ScatteringRig rig(seed);
    CorrectionSession session(r, kFs, rig.plant().limits(), FloorRun(),
                              InverseOf(PerturbedModel(), 1.0, r.size()));
    session.SetNoiseFloor(WhiteFloorPercent(session, r));
    RunSession(session, PlayOn(rig));
    PrintHistory("band", session);
    ASSERT_TRUE(session.status() == SessionStatus::kAtFloor ||
                session.status() == SessionStatus::kStalled)
        << session.message();
    at_floor += session.status() == SessionStatus::kAtFloor ? 1 : 0;
    const auto& h = session.history();
    int within = 0, repeats = 0;
    for (const auto& rec : h) {
      within += rec.within_scatter ? 1 : 0;
      repeats += rec.repeat ? 1 : 0;
      EXPECT_FALSE(rec.within_scatter && rec.rolled_back);
    }
    // The streak that ended it, judged with the floor the repeats measured: within the band.
    EXPECT_GE(within, 1);
    for (const auto& rec : h) {
      if (rec.index > session.state().best_index && !rec.repeat) {
        EXPECT_TRUE(rec.within_scatter) << rec.index;
        EXPECT_LE(rec.metrics.rel_rms_error_percent - session.best_error_percent(),
                  session.scatter_percent());
      }
    }
    ASSERT_EQ(repeats, FloorRun().floor_replays);
    ASSERT_TRUE(h.back().repeat);
    EXPECT_EQ(session.kept_drive_replays(), 1 + FloorRun().floor_replays);
    // The repeat replays the kept drive itself, exactly.
    EXPECT_LE(rig.plays(), FloorRun().max_iterations + 1 + FloorRun().floor_replays);
    // What the session measured against 12 fresh replays of its kept drive: the floor from one
    // pair to within a factor 2 (one pair of a disturbance with few degrees of freedom), the
    // kept drive within 1.5x the floor by the fresh replays too.
    const Fresh fresh = MeasureFresh(rig, r, session.best_drive(), session.window());
    std::printf(
        "seed %d: %zu replays, best %.4f %%, kept %.4f %% over %d, floor %.4f %% (band "
        "%.4f %%); fresh: e_rel %.4f %%, floor %.4f %%, ratio %.2f\n",
        static_cast<int>(seed), h.size(), session.best_error_percent(),
        session.kept_drive_error_percent(), session.kept_drive_replays(), session.floor_percent(),
        session.scatter_percent(), fresh.e_rel_percent, fresh.floor_percent,
        fresh.e_rel_percent / fresh.floor_percent);
    EXPECT_GT(session.measured_floor_percent(), 0.5 * fresh.floor_percent);
    EXPECT_LT(session.measured_floor_percent(), 2.0 * fresh.floor_percent);
    // The label against the 12 fresh replays: the 3 replays of the kept drive put its ratio to
    // the floor within about +-30 % (0.69-1.36x the fresh floor on these seeds), so "at floor"
    // is right to within that: never for a drive whose fresh ratio is above 1.6, and "stalled"
    // never for one below 1.4.
    const double fresh_ratio = fresh.e_rel_percent / fresh.floor_percent;
    if (session.status() == SessionStatus::kAtFloor) {
      EXPECT_LE(session.kept_drive_error_percent(), kAtFloorRatio * session.floor_percent());
      EXPECT_LE(fresh_ratio, 1.6);
    } else {
      EXPECT_GE(fresh_ratio, 1.4);
    }
    EXPECT_TRUE(rig.plant().violations().empty());
  }
  EXPECT_GE(at_floor, 6);  // measured: 7 of 8 (seed 4 stalled, its fresh ratio 1.59)
}

// A real divergence on the same scattering rig (a model of the wrong sign, no learning): the
// errors grow far beyond any scatter, so they are rolled back, not within the scatter, and the
// session ends "diverged" with u_0 kept, without replaying it.
TEST(SessionScatter, RealDivergenceStillDiverges) {
  const Eigen::VectorXd r = Reference(8.0, 14);
  ScatteringRig rig(4);
  CorrectionOptions options;
  options.initial_drive = InitialDrive::kReference;
  options.learning.mode = LearningMode::kNone;
  CorrectionSession session(r, kFs, rig.plant().limits(), options,
                            InverseOf(rig.plant(), -1.0, r.size()));
  session.SetNoiseFloor(WhiteFloorPercent(session, r));
  RunSession(session, PlayOn(rig));
  EXPECT_EQ(session.status(), SessionStatus::kDiverged) << session.message();
  EXPECT_EQ(ToString(session.status()), "diverged");
  const auto& h = session.history();
  ASSERT_EQ(h.size(), 3u);  // u_0 and two roll-backs, no repeat
  EXPECT_TRUE(h[1].rolled_back && h[2].rolled_back);
  EXPECT_FALSE(h[1].within_scatter || h[2].within_scatter);
  EXPECT_EQ(session.state().best_index, 0);
}

// A rig whose noise floor is not known (a controller bridge without measurement_noise_rms_m):
// a divergence below 2.4x the best (a gain of 1.9 against a model 1/1.5 of the rig's gain, no
// learning) might be scatter, so the best drive is replayed; the floor its replays measure is
// far below the streak's excess: still "diverged", after the repeats.
TEST(SessionScatter, GrowthBeyondTheMeasuredBandIsDivergence) {
  const Eigen::VectorXd r = Reference(8.0, 22);
  ScatteringRig rig(5);
  CorrectionOptions options;
  options.learning.mode = LearningMode::kNone;
  options.tolerance_percent = 0.0;
  options.stall_threshold = 0.0;
  options.gain = 1.9;
  options.gain_reduction = 0.99;  // keep the overshoot: the streak must grow
  options.initial_drive = InitialDrive::kReference;
  CorrectionSession session(r, kFs, rig.plant().limits(), options,
                            InverseOf(rig.plant(), 1.0 / 1.5, r.size()));
  RunSession(session, PlayOn(rig));
  PrintHistory("growth", session);
  EXPECT_EQ(session.status(), SessionStatus::kDiverged) << session.message();
  const auto& h = session.history();
  ASSERT_EQ(h.size(), 3u + static_cast<std::size_t>(options.floor_replays));
  EXPECT_TRUE(h[1].rolled_back && h[2].rolled_back);  // no floor known yet: no band
  EXPECT_TRUE(h.back().repeat);
  EXPECT_GT(session.measured_floor_percent(), 0.0);
  EXPECT_GT(h[1].metrics.rel_rms_error_percent - session.best_error_percent(),
            10.0 * session.scatter_percent());
}

TEST(SessionScatter, OutcomeNamesRoundTrip) {
  for (SessionStatus s :
       {SessionStatus::kRunning, SessionStatus::kConverged, SessionStatus::kStalled,
        SessionStatus::kMaxIterations, SessionStatus::kDiverged, SessionStatus::kRefused,
        SessionStatus::kAtFloor}) {
    EXPECT_EQ(SessionStatusFromString(ToString(s)), s);
  }
  EXPECT_EQ(ToString(SessionStatus::kAtFloor), "at_floor");
  EXPECT_THROW(SessionStatusFromString("floor"), std::invalid_argument);
}

// Saved while the repeat of the kept drive is pending and resumed: the same end, bit for bit.
TEST(SessionScatter, ResumedDuringTheRepeatEndsAsUninterrupted) {
  const Eigen::VectorXd r = Reference(16.0, 21);
  ScatteringRig straight_rig(1);
  CorrectionSession straight(r, kFs, straight_rig.plant().limits(), FloorRun(),
                             InverseOf(PerturbedModel(), 1.0, r.size()));
  straight.SetNoiseFloor(WhiteFloorPercent(straight, r));
  RunSession(straight, PlayOn(straight_rig));
  ASSERT_EQ(straight.status(), SessionStatus::kAtFloor) << straight.message();

  ScatteringRig rig(1);
  auto first = std::make_unique<CorrectionSession>(r, kFs, rig.plant().limits(), FloorRun(),
                                                   InverseOf(PerturbedModel(), 1.0, r.size()));
  first->SetNoiseFloor(WhiteFloorPercent(*first, r));
  while (!first->pending().repeat) {
    const PendingDrive& d = first->pending();
    first->SubmitResponse(rig.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1));
  }
  const std::string saved = SerializeSessionState(first->state());
  first.reset();
  CorrectionSession resumed = CorrectionSession::Resume(DeserializeSessionState(saved),
                                                        InverseOf(PerturbedModel(), 1.0, r.size()));
  ASSERT_TRUE(resumed.pending().repeat);
  RunSession(resumed, PlayOn(rig));
  EXPECT_EQ(resumed.status(), straight.status());
  EXPECT_EQ(resumed.message(), straight.message());
  EXPECT_EQ(resumed.kept_drive_error_percent(), straight.kept_drive_error_percent());
  EXPECT_EQ(resumed.measured_floor_percent(), straight.measured_floor_percent());
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.best_drive(), straight.best_drive(), 0.0));
}

// A drive the rig refused to play (its limits, a motion guard) ends the session refused with
// the best drive and the history kept; nothing is pending after it.
TEST(CorrectionSession, RefusePendingKeepsTheBestDrive) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::VectorXd r = Reference(8.0, 23);
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  CorrectionSession session(r, kFs, plant.limits(), options,
                            InverseOf(PerturbedModel(), 1.0, r.size()));
  for (int i = 0; i < 2; ++i) {
    const PendingDrive& d = session.pending();
    session.SubmitResponse(plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1));
  }
  const Eigen::VectorXd best = session.best_drive();
  session.RefusePending("drive refused: the rig's velocity would reach 2.1 m/s");
  EXPECT_EQ(session.status(), SessionStatus::kRefused);
  EXPECT_NE(session.message().find("iteration 2: drive refused: the rig's velocity"),
            std::string::npos)
      << session.message();
  EXPECT_NE(session.message().find("best drive kept (iteration 1"), std::string::npos)
      << session.message();
  EXPECT_EQ(session.history().size(), 2u);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.best_drive(), best, 0.0));
  EXPECT_THROW(session.pending(), std::logic_error);
  EXPECT_THROW(session.RefusePending("again"), std::logic_error);
}

}  // namespace
}  // namespace rigloop::correction

namespace rigloop::correction {
namespace {

// learning.measured_step (measured_step.hpp): the first learned step keeps learning.step_gain;
// once a learned step was played its measured response sets the next step's gain per window
// (on a linear plant whose learned response is right, about the target), the record's gain
// is then gamma alone, and the gains are part of the state (a session resumed after the
// measurement offers the same drives bit for bit). With measured_step none nothing is measured.
TEST(CorrectionSession, MeasuresTheNextLearnedStepsGainAndResumesIt) {
  const Eigen::VectorXd r = Reference(8.0, 17);
  const FakeTfPlant model = PerturbedModel();
  CorrectionOptions options;
  options.tolerance_percent = 0.0;
  options.max_iterations = 5;
  options.stall_threshold = 0.0;
  options.learning.origin = LearningOrigin::kNone;
  options.learning.measured_step = LearningOrigin::kAlways;
  options.learning.measured_window_s = 0.5;
  options.learning.measured_step_target = 0.9;  // away from step_gain (0.7), to tell them apart
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  CorrectionSession session(r, kFs, plant.limits(), options, InverseOf(model, 1.0, r.size()));
  auto play = [&](CorrectionSession& s, CorrectionSession* twin) {
    const PendingDrive d = s.pending();
    const Eigen::VectorXd y = plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
    s.SubmitResponse(y);
    if (twin != nullptr) twin->SubmitResponse(y);
  };
  play(session, nullptr);  // iteration 0
  play(session, nullptr);  // iteration 1, the model's step: nothing measured yet
  EXPECT_EQ(session.state().measured_gains.size(), 0);
  EXPECT_NEAR(session.pending().gain, session.state().gain * options.learning.step_gain, 1e-15);
  play(session, nullptr);  // iteration 2, the first learned step: measured
  const Eigen::VectorXd& gains = session.state().measured_gains;
  ASSERT_EQ(gains.size(), 16);  // 8 s in windows of 0.5 s
  int measured = 0;
  for (Eigen::Index w = 0; w < gains.size(); ++w) {
    EXPECT_GE(gains[w], kMinMeasuredGain);
    EXPECT_LE(gains[w], 1.0);
    // The plant responds as learned (rho about 1): about the target.
    if (std::abs(gains[w] - options.learning.measured_step_target) < 0.05) ++measured;
  }
  EXPECT_GE(measured, 12);
  EXPECT_DOUBLE_EQ(session.pending().gain, session.state().gain);

  CorrectionSession resumed = CorrectionSession::Resume(
      DeserializeSessionState(SerializeSessionState(session.state())),
      InverseOf(model, 1.0, r.size()));
  EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  while (!session.done()) {
    play(session, &resumed);
    if (session.done()) break;
    EXPECT_TRUE(rigloop::testing::AllNearAbs(resumed.pending().drive_m, session.pending().drive_m, 0.0));
  }
  EXPECT_EQ(resumed.status(), session.status());

  options.learning.measured_step = LearningOrigin::kNone;
  FakeTfPlant fixed_plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  CorrectionSession fixed(r, kFs, fixed_plant.limits(), options, InverseOf(model, 1.0, r.size()));
  RunSession(fixed, PlayOn(fixed_plant));
  EXPECT_EQ(fixed.state().measured_gains.size(), 0);
  ASSERT_GE(fixed.history().size(), 4u);
  EXPECT_NEAR(fixed.history()[3].gain, fixed.history()[3].gain > 0 ? 0.7 * options.gain : 0.0, 1e-12);
  // Corrupt gains in a saved state are refused by name.
  SessionState bad = session.state();
  bad.measured_gains = Eigen::VectorXd::Constant(16, 1.5);
  EXPECT_THROW(DeserializeSessionState(SerializeSessionState(bad)), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
