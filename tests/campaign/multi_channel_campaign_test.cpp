// The in-process multi-channel campaign (services/campaign/multi_channel_campaign) on a coupled
// linear fake MultiChannelPlant (tests/support/fake_multi_channel_rig.hpp): identification,
// model (ss, ssest, H1), matrix inverse and session to convergence per channel; the diagonal
// inverse on the same rig; bad input refused before anything is played; a drive the rig refuses
// ends the campaign refused with the best drive kept.
#include "services/campaign/multi_channel_campaign.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "tests/support/campaign_print.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/fake_multi_channel_rig.hpp"
#include "tests/support/road_drives.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::FakeMultiChannelRig;
using rigloop::testing::MakeFourPosterPlant;
using rigloop::testing::MakeTwoPostPlant;

constexpr double kFs = 512.0;

// The rig's noise-free coupled responses to road drives at rest for the first and last 1.5 s
// (longer than the 1 s taper every drive gets): an exact drive exists.
Eigen::MatrixXd Reference(const testing::FakeMultiChannelPlant& plant, std::uint64_t seed) {
  return plant.Simulate(testing::RoadDrives(
      plant.channels(), kFs,
      {.duration_s = 20.0, .first_seed = seed, .seed_step = 1, .peak_displacement_m = 0.01}));
}

MultiChannelCampaignSettings Settings(Eigen::Index channels, MultiChannelMethod method) {
  MultiChannelCampaignSettings s;
  for (Eigen::Index c = 0; c < channels; ++c)
    s.controlled.push_back("response" + std::to_string(c));
  s.method = method;
  s.correction.tolerance_percent = 0.1;
  s.correction.max_iterations = 6;
  return s;
}

void Print(const std::string& name, const MultiChannelCampaignResult& r) {
  rigloop::testing::PrintCampaign(name, r);
}

TEST(MultiChannelCampaign, ConvergesOnACoupledTwoPostAndFourPosterRig) {
  struct Case {
    int n;
    MultiChannelMethod method;
    Eigen::Index order;  // the plants' exact orders: 2 per mode
  };
  for (const Case& c :
       {Case{2, MultiChannelMethod::kSubspace, 8}, Case{2, MultiChannelMethod::kFrf, 0},
        Case{4, MultiChannelMethod::kSubspace, 16}}) {
    FakeMultiChannelRig rig(c.n == 2 ? MakeTwoPostPlant(kFs, 0.6, 1e-6)
                                     : MakeFourPosterPlant(kFs, 1e-6));
    MultiChannelCampaignSettings settings = Settings(c.n, c.method);
    settings.orders = {c.order};
    const MultiChannelCampaignResult r =
        RunMultiChannelCampaign(rig, Reference(rig.plant(), 21), kFs, settings);
    const std::string name =
        std::to_string(c.n) + "x" + std::to_string(c.n) + " " + ToString(c.method);
    Print(name, r);
    EXPECT_EQ(r.status, correction::SessionStatus::kConverged) << name << ": " << r.message;
    ASSERT_EQ(r.final_percent.size(), static_cast<std::size_t>(c.n));
    for (double e : r.final_percent) EXPECT_LE(e, 0.1) << name;
    // The identified model is within a few percent of the rig (ss: exact order; H1: Welch's
    // leakage bias of about 2 %): 3 corrections at most.
    EXPECT_LE(r.iterations.back().index, 3) << name;
    EXPECT_TRUE(r.convergence_check.ok) << r.convergence_check.message;
    EXPECT_EQ(r.replays, static_cast<int>(r.iterations.size()) + 1);
    EXPECT_EQ(r.replays, rig.plays());
    EXPECT_TRUE(rig.plant().violations().empty());
    EXPECT_EQ(r.final_drive_m.cols(), c.n);
  }
}

TEST(MultiChannelCampaign, TheDiagonalInverseEndsAtLeastTwiceWorseOnAStronglyCoupledRig) {
  FakeMultiChannelRig full_rig(MakeTwoPostPlant(kFs, 0.7, 1e-6));
  FakeMultiChannelRig diagonal_rig(MakeTwoPostPlant(kFs, 0.7, 1e-6));
  const Eigen::MatrixXd reference = Reference(full_rig.plant(), 31);
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  settings.correction.max_iterations = 5;
  const MultiChannelCampaignResult full =
      RunMultiChannelCampaign(full_rig, reference, kFs, settings);
  settings.coupling = correction::CouplingMode::kDiagonal;
  const MultiChannelCampaignResult diagonal =
      RunMultiChannelCampaign(diagonal_rig, reference, kFs, settings);
  Print("full", full);
  Print("diagonal", diagonal);
  EXPECT_EQ(full.status, correction::SessionStatus::kConverged) << full.message;
  EXPECT_TRUE(diagonal.status == correction::SessionStatus::kDiverged ||
              diagonal.final_worst_percent >= 2.0 * full.final_worst_percent)
      << diagonal.message;
  // The check before the first replay foresees it: the diagonal inverse contracts by barely
  // anything near the heave mode (measured 0.997 at 7.8 Hz, the full one 0.73 at the band edge).
  EXPECT_GT(diagonal.convergence_check.max_factor, 0.9) << diagonal.convergence_check.message;
  EXPECT_LT(full.convergence_check.max_factor, 0.8) << full.convergence_check.message;
}

std::string Refusal(FakeMultiChannelRig& rig, const Eigen::MatrixXd& reference, double rate,
                    const MultiChannelCampaignSettings& settings) {
  try {
    RunMultiChannelCampaign(rig, reference, rate, settings);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(MultiChannelCampaign, RefusesBadInputBeforeAnythingIsPlayed) {
  FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.3, 1e-6));
  const Eigen::MatrixXd reference = Reference(rig.plant(), 3);
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  EXPECT_NE(
      Refusal(rig, reference, 500.0, settings).find("it is at 500 Hz, the rig runs at 512 Hz"),
      std::string::npos);
  MultiChannelCampaignSettings unknown = settings;
  unknown.controlled[1] = "body.acceleration";
  EXPECT_NE(Refusal(rig, reference, kFs, unknown).find("no response channel 'body.acceleration'"),
            std::string::npos)
      << Refusal(rig, reference, kFs, unknown);
  EXPECT_NE(Refusal(rig, reference.leftCols(1), kFs, settings)
                .find("has 1 columns, expected 2 (response0, response1)"),
            std::string::npos);
  Eigen::MatrixXd nan = reference;
  nan(1234, 1) = std::nan("");
  EXPECT_NE(
      Refusal(rig, nan, kFs, settings).find("channel 'response1' holds NaN or inf at sample 1234"),
      std::string::npos);
  MultiChannelCampaignSettings noise = settings;
  noise.excitation.kind = correction::ExcitationKind::kMultisine;
  EXPECT_NE(Refusal(rig, reference, kFs, noise).find("use uniform_noise"), std::string::npos);
  // An inverse band above the rig's Nyquist frequency (256 Hz here): refused at the rig's rate
  // before the identification run, as the command line refuses it (a corrector node's request
  // reaches the campaign without the command line's checks).
  MultiChannelCampaignSettings band = settings;
  band.inverse.band_high_hz = 300.0;
  EXPECT_NE(Refusal(rig, reference, kFs, band).find("inverse: band_high_hz must lie in"),
            std::string::npos)
      << Refusal(rig, reference, kFs, band);
  // An identification run beyond the single-channel campaign's 600 s bound, likewise.
  MultiChannelCampaignSettings longer = settings;
  longer.excitation.duration_s = 601.0;
  EXPECT_NE(Refusal(rig, reference, kFs, longer).find("identification.duration_s is 601 s"),
            std::string::npos)
      << Refusal(rig, reference, kFs, longer);
  // A Welch segment longer than the identification run: its H1 cannot be formed, so the run is
  // not played (it was, and the campaign failed after it).
  MultiChannelCampaignSettings segment = settings;
  segment.welch.segment_length = 65536;
  EXPECT_NE(Refusal(rig, reference, kFs, segment)
                .find("frf.segment_length 65536 samples is longer than the identification run's"),
            std::string::npos)
      << Refusal(rig, reference, kFs, segment);
  EXPECT_EQ(rig.plays(), 0);
}

// The rig (as a motion guard would) refuses a correction drive the per-channel safety pass let
// through: the campaign ends refused naming the channel, nothing is played after it, and the
// result is the best of what was played, the same as a campaign that was given only the
// corrections before the refused one (same plant, same noise streams: the same replays).
TEST(MultiChannelCampaign, ARefusedCorrectionDriveEndsTheCampaignWithTheBestDriveKept) {
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  settings.correction.tolerance_percent = 0.0;  // never converged: every correction is played
  settings.correction.stall_threshold = 0.0;
  settings.correction.max_iterations = 6;
  FakeMultiChannelRig probe(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  const Eigen::MatrixXd reference = Reference(probe.plant(), 21);
  // Attempt 1 is the identification, attempt 2 iteration 0, so attempt k + 2 is iteration k.
  for (int refused_iteration : {0, 1, 3}) {
    SCOPED_TRACE("refused iteration " + std::to_string(refused_iteration));
    FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
    rig.RefuseAttempt(refused_iteration + 2, "drive1");
    const MultiChannelCampaignResult r = RunMultiChannelCampaign(rig, reference, kFs, settings);
    Print("refused at " + std::to_string(refused_iteration), r);
    EXPECT_EQ(r.status, correction::SessionStatus::kRefused) << r.message;
    EXPECT_EQ(r.message.rfind("iteration " + std::to_string(refused_iteration) +
                                  ": drive refused: drive1: the fake motion guard refuses",
                              0),
              0u)
        << r.message;
    EXPECT_EQ(r.iterations.size(), static_cast<std::size_t>(refused_iteration));
    EXPECT_EQ(r.replays, refused_iteration + 1);
    EXPECT_EQ(rig.plays(), refused_iteration + 1);
    EXPECT_EQ(rig.attempts(), refused_iteration + 2);  // nothing tried after the refusal
    EXPECT_TRUE(rig.plant().violations().empty());
    if (refused_iteration == 0) {
      EXPECT_NE(r.message.find("no drive was measured"), std::string::npos) << r.message;
      EXPECT_EQ(r.final_drive_m.size(), 0);
      continue;
    }
    // The campaign that stops by itself after the corrections before the refused one.
    MultiChannelCampaignSettings shorter = settings;
    shorter.correction.max_iterations = refused_iteration - 1;
    FakeMultiChannelRig free_rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
    const MultiChannelCampaignResult expected =
        RunMultiChannelCampaign(free_rig, reference, kFs, shorter);
    ASSERT_EQ(expected.status, correction::SessionStatus::kMaxIterations) << expected.message;
    ASSERT_EQ(expected.iterations.size(), r.iterations.size());
    int best = -1;  // the accepted iterations improve, so the last one accepted is the best
    for (const auto& it : expected.iterations) {
      if (!it.rolled_back) best = it.index;
    }
    EXPECT_NE(r.message.find("best drive kept (iteration " + std::to_string(best)),
              std::string::npos)
        << r.message;
    ASSERT_EQ(r.final_drive_m.rows(), reference.rows());
    ASSERT_EQ(r.final_drive_m.cols(), 2);
    EXPECT_TRUE(testing::AllNearAbs(r.final_drive_m, expected.final_drive_m, 1e-12));
    EXPECT_NEAR(r.final_worst_percent, expected.final_worst_percent, 1e-9);
    ASSERT_EQ(r.final_percent.size(), 2u);
    for (std::size_t i = 0; i < 2; ++i)
      EXPECT_NEAR(r.final_percent[i], expected.final_percent[i], 1e-9);
    // The kept drive is the best one played.
    double least = r.iterations.front().worst_percent;
    for (const auto& it : r.iterations) least = std::min(least, it.worst_percent);
    EXPECT_NEAR(r.final_worst_percent, least, 1e-12);
  }
}

// Identification around the trajectory: one replay of u_0 + e after iteration 0, the model fitted
// to the change it makes replaces the session's, every drive (u_0 + e included) within the
// channels' limits; a u_0 + e the rig refuses leaves the identification run's model, as a
// campaign without the replay, and says why.
TEST(MultiChannelCampaign, AroundTheTrajectoryOneReplayMoreAndEveryDriveWithinItsLimits) {
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  settings.trajectory = MultiChannelTrajectory::kSuperposed;
  settings.trajectory_level_m = 0.001;  // a tenth of the 10 mm road drives
  FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  const Eigen::MatrixXd reference = Reference(rig.plant(), 21);
  const MultiChannelCampaignResult r = RunMultiChannelCampaign(rig, reference, kFs, settings);
  Print("around the trajectory", r);
  for (const auto& line : r.trajectory_candidates) std::cout << "  " << line << "\n";
  EXPECT_EQ(r.status, correction::SessionStatus::kConverged) << r.message;
  EXPECT_EQ(r.replays, static_cast<int>(r.iterations.size()) + 2);
  EXPECT_EQ(rig.plays(), r.replays);
  ASSERT_EQ(r.trajectory_candidates.size(), 2u);
  EXPECT_EQ(r.trajectory_candidates[0].rfind("ss(8, moesp): ", 0), 0u);
  EXPECT_NE(r.trajectory_candidates[1].find("(rest)"), std::string::npos);
  EXPECT_TRUE(rig.plant().violations().empty());

  FakeMultiChannelRig refusing(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  refusing.RefuseAttempt(3, "drive0");  // 1: identification, 2: iteration 0, 3: u_0 + e
  const MultiChannelCampaignResult kept =
      RunMultiChannelCampaign(refusing, reference, kFs, settings);
  ASSERT_EQ(kept.trajectory_candidates.size(), 1u);
  EXPECT_EQ(kept.trajectory_candidates[0].rfind(
                "no replay around the trajectory: u_0 + e refused by the rig: drive refused: "
                "drive0",
                0),
            0u)
      << kept.trajectory_candidates[0];
  EXPECT_FALSE(kept.trajectory_model);
  MultiChannelCampaignSettings rest = settings;
  rest.trajectory = MultiChannelTrajectory::kRest;
  FakeMultiChannelRig plain(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  const MultiChannelCampaignResult expected = RunMultiChannelCampaign(plain, reference, kFs, rest);
  EXPECT_EQ(kept.replays, expected.replays);
  EXPECT_EQ(kept.status, expected.status) << kept.message;
  EXPECT_TRUE(testing::AllNearAbs(kept.final_drive_m, expected.final_drive_m, 1e-12));
}

// Sets the fits' stop flag when a chosen step is recorded (as SIGINT sets a command's), and never
// asks to stop between replays: what ends the campaign is the flag read inside a fit.
class StopInTheFit final : public MultiChannelCampaignObserver {
 public:
  explicit StopInTheFit(bool after_iteration_0) : after_iteration_0_(after_iteration_0) {}
  void OnIdentification(const Eigen::MatrixXd&, const Eigen::MatrixXd&) override {
    if (!after_iteration_0_) flag_.store(true);
  }
  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd&,
                   const Eigen::MatrixXd&) override {
    if (after_iteration_0_ && record.index == 0) flag_.store(true);
  }
  void OnModel(const MultiChannelCampaignResult&) override { ++models_; }
  const core::StopFlag* FitStopFlag() override { return &flag_; }
  int models() const { return models_; }

 private:
  bool after_iteration_0_;
  core::StopFlag flag_{false};
  int models_ = 0;
};

// The state-space fits (subspace, ssest, the model around the trajectory) read the stop flag
// (they did not: a stop waited for the fit, and the campaign went on to iteration 0): set after
// the identification run, the campaign ends stopped without a model or an iteration; set after
// iteration 0 of a campaign fitted around the trajectory, it ends stopped there, in that fit.
TEST(MultiChannelCampaign, AStopFlagSetDuringAFitEndsTheCampaignStopped) {
  for (const MultiChannelMethod method :
       {MultiChannelMethod::kSubspace, MultiChannelMethod::kPem}) {
    MultiChannelCampaignSettings settings = Settings(2, method);
    settings.orders = {8};
    FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
    StopInTheFit observer(false);
    const MultiChannelCampaignResult r =
        RunMultiChannelCampaign(rig, Reference(rig.plant(), 21), kFs, settings, &observer);
    EXPECT_EQ(r.status, correction::SessionStatus::kRunning)
        << ToString(method) << ": " << r.message;
    EXPECT_TRUE(r.iterations.empty()) << ToString(method);
    EXPECT_EQ(observer.models(), 0) << ToString(method);
    EXPECT_EQ(rig.plays(), 1) << ToString(method);  // the identification run only
  }
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  settings.trajectory = MultiChannelTrajectory::kSuperposed;
  settings.trajectory_level_m = 0.001;
  FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  StopInTheFit observer(true);
  const MultiChannelCampaignResult r =
      RunMultiChannelCampaign(rig, Reference(rig.plant(), 21), kFs, settings, &observer);
  EXPECT_EQ(r.status, correction::SessionStatus::kRunning) << r.message;
  ASSERT_EQ(r.iterations.size(), 1u);
  EXPECT_FALSE(r.trajectory_model);
  EXPECT_EQ(rig.plays(), 3);  // identification, iteration 0, u_0 + e
  EXPECT_EQ(r.replays, 3);
}

// The identification options of the road simulators on the fake two-post: pink noise and the low
// band fitted at a decimated rate, blended below low_band_hz with the full-rate model.
TEST(MultiChannelCampaign, PinkNoiseAndADecimatedLowBandFit) {
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  settings.excitation_shape.spectrum = correction::ExcitationSpectrum::kPink;
  settings.low_band_hz = 20.0;
  settings.low_band_decimation = 8;
  settings.low_band_orders = {4, 8};
  FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  const MultiChannelCampaignResult r =
      RunMultiChannelCampaign(rig, Reference(rig.plant(), 21), kFs, settings);
  Print("pink, low band", r);
  for (const auto& line : r.candidates) std::cout << "  " << line << "\n";
  ASSERT_EQ(r.candidates.size(), 3u);  // ss(8), then ss(8) + each low-band order
  EXPECT_NE(r.candidates[1].find("ss(8, moesp) + low ss(4, /8): "), std::string::npos)
      << r.candidates[1];
  EXPECT_NE(r.model.find(" + low ss("), std::string::npos) << r.model;
  EXPECT_EQ(r.status, correction::SessionStatus::kConverged) << r.message;
  EXPECT_TRUE(rig.plant().violations().empty());
  // A low band the decimated rate cannot hold is refused before anything is played.
  FakeMultiChannelRig untouched(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  settings.low_band_decimation = 16;  // 512 Hz / 16 / 2 = 16 Hz < 20 Hz
  EXPECT_NE(
      Refusal(untouched, Reference(untouched.plant(), 21), kFs, settings)
          .find("low_band_hz 20 Hz is not below the decimated rate's Nyquist frequency 16 Hz"),
      std::string::npos);
  EXPECT_EQ(untouched.plays(), 0);
}

// Nothing is played when the rig refuses the identification drive: the campaign throws that
// refusal, as for every other input it cannot use.
TEST(MultiChannelCampaign, ARefusedIdentificationDriveThrows) {
  FakeMultiChannelRig rig(MakeTwoPostPlant(kFs, 0.6, 1e-6));
  const Eigen::MatrixXd reference = Reference(rig.plant(), 21);
  MultiChannelCampaignSettings settings = Settings(2, MultiChannelMethod::kSubspace);
  settings.orders = {8};
  rig.RefuseAttempt(1, "drive0");
  EXPECT_EQ(Refusal(rig, reference, kFs, settings).rfind("drive refused: drive0: ", 0), 0u)
      << Refusal(rig, reference, kFs, settings);
  EXPECT_EQ(rig.plays(), 0);
}

}  // namespace
}  // namespace rigloop::services
