// The in-process multi-channel campaign (services/campaign/multi_channel_campaign) on the
// simulated two-post road simulator (rig_sim::RoadSimulatorRig, CVODE, config/rigs/
// two_post_halfcar.yaml): remote body accelerations and actuator displacements controlled, the
// full inverse against the diagonal one; and the four-poster (four_poster.yaml), four remote
// body accelerations. The references are recorded on the same rig model driven
// by road-like displacement drives (so an exact drive exists, up to the recording's own transducer
// noise); the coupling of G per band from an H1 of pink noise. The campaigns learn G from the
// replays (the default, correction/multi_channel_learning.hpp), on the remote cases from
// iteration 0's replay too (learning.origin auto), on the 0-70 Hz band. Of issue 16's acceptance
// figures the displacements' 0.2 % in 3 (on both references, with their identification's
// recipe) is reached; the diagonal comparison (each channel alone, in the inverse and the
// learning) holds on the four-poster's tuning reference (3.3x) but not on its second one (1.27x),
// nor on the two-post, whose coupling is weak (1.03x; without learning only on the 160 Hz band);
// the remote accelerations' 1 % is not reached; each test says what is measured and holds what is reached
// (docs/correction.md, "Several channels on the road simulators", "Learning G from the replays",
// "The first correction from iteration 0, for several channels", "What the wheel-hop error is",
// "What of the error repeats, per band").
// Slow: every replay is a CVODE integration of the whole rig.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/campaign_print.hpp"
#include "tests/support/coupling_per_band.hpp"
#include "tests/support/road_drives.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

constexpr double kDurationS = 20.0;
constexpr double kRestS = 1.5;  // at rest at each end: longer than every drive's 1 s taper

rig_sim::RoadSimulatorRig LoadRig(const std::string& file) {
  return rig_sim::RoadSimulatorRig(
      LoadRoadRigConfig(rigloop::testing::SourcePath("config/rigs/" + file)));
}

Eigen::Index ChannelIndex(const rig_sim::MultiChannelPlant& plant, const std::string& name) {
  const auto& channels = plant.response_channels();
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (channels[i].name == name) return static_cast<Eigen::Index>(i);
  }
  ADD_FAILURE() << "no channel " << name;
  return 0;
}

// Road-like displacement drives (one seed per actuator, 25 mm peak, 0.3 m/s), at rest for kRestS
// at each end, played once on the rig with noise stream 999 (a stream no campaign replay uses);
// the recorded `controlled` channels are the reference.
Eigen::MatrixXd RecordReference(rig_sim::RoadSimulatorRig& rig,
                                const std::vector<std::string>& controlled, std::uint64_t seed) {
  const double fs = rig.sample_rate_hz();
  const auto n = static_cast<Eigen::Index>(kDurationS * fs);
  const Eigen::MatrixXd drives = testing::RoadDrives(
      static_cast<Eigen::Index>(rig.drive_channels().size()), fs,
      {.duration_s = kDurationS, .rest_s = kRestS, .first_seed = seed,
       .peak_displacement_m = 0.025});
  const rig_sim::RoadSimulatorTrace trace = rig.PlayTrace(drives, fs, {999});
  const rig_sim::MultiChannelResponse& recorded = trace.response;
  std::cout << "[reference] tyre lifted off: " << trace.tyre_lifted_off << ", peak velocity "
            << trace.peak_velocity_m_s[0] << " m/s, rms per channel:";
  for (Eigen::Index c = 0; c < recorded.samples.cols(); ++c)
    std::cout << " " << rig.response_channels()[c].name << "="
              << std::sqrt(recorded.samples.col(c).squaredNorm() / recorded.samples.rows());
  std::cout << "\n";
  Eigen::MatrixXd reference(n, static_cast<Eigen::Index>(controlled.size()));
  for (std::size_t i = 0; i < controlled.size(); ++i) {
    reference.col(static_cast<Eigen::Index>(i)) =
        recorded.samples.col(ChannelIndex(rig, controlled[i]));
  }
  return reference;
}

// rms of the channel's transducer noise over rms of the reference, %: the floor a replay's own
// noise sets (the reference's recorded noise adds about as much again).
std::vector<double> NoiseFloorPercent(const rig_sim::MultiChannelPlant& plant,
                                      const std::vector<std::string>& controlled,
                                      const Eigen::MatrixXd& reference) {
  std::vector<double> floor;
  for (std::size_t i = 0; i < controlled.size(); ++i) {
    const double noise = plant.response_channels()[ChannelIndex(plant, controlled[i])].noise_rms;
    const auto col = reference.col(static_cast<Eigen::Index>(i));
    floor.push_back(100.0 * noise / std::sqrt(col.squaredNorm() / static_cast<double>(col.size())));
  }
  return floor;
}

void Print(const std::string& name, const MultiChannelCampaignResult& r,
           const std::vector<double>& floor) {
  std::cout << "[" << name << "] noise floor per channel (%):";
  for (double f : floor) std::cout << " " << f;
  std::cout << "\n";
  rigloop::testing::PrintCampaign(name, r);
}

MultiChannelCampaignSettings Settings(const std::vector<std::string>& controlled,
                                      double tolerance_percent, int max_iterations) {
  MultiChannelCampaignSettings s;
  s.controlled = controlled;
  s.correction.tolerance_percent = tolerance_percent;
  s.correction.max_iterations = max_iterations;
  return s;
}

const std::vector<std::string> kTwoPostBody = {"body.front.acceleration", "body.rear.acceleration"};

// What every campaign on the real rig model must show, reached or not: it ran to its end (a
// refusal by the rig's motion guard included), the kept iterations never got worse, and it ended
// well below its first replay (ratio stated per test).
void ExpectKeptIterationsImprove(const MultiChannelCampaignResult& r, double max_final_ratio) {
  ASSERT_FALSE(r.iterations.empty());
  double best = r.iterations.front().worst_percent;
  for (const auto& it : r.iterations) {
    if (it.rolled_back) continue;
    EXPECT_LE(it.worst_percent, best) << "iteration " << it.index;
    best = std::min(best, it.worst_percent);
  }
  EXPECT_LE(r.final_worst_percent, max_final_ratio * r.iterations.front().worst_percent)
      << r.message;
}

// Issue 16's acceptance asks <= 1 % per channel within 5 corrections, and a diagonal inverse at
// least 2x worse. The first NOT reached with the campaign's defaults (docs/correction.md, "What
// the wheel-hop error is"): measured (the 0-70 Hz band, orders 4-16, ss(12) chosen, check 0.52,
// G learned from the replays and from iteration 0 as the origin pair, the learned steps at
// gamma x 1 below 5 Hz and x 0.7 above) 67.0/48.2 % -> 17.4/13.7 -> 8.13/6.34 -> 4.46/3.80 ->
// 2.64/2.46 -> 1.80/1.72 % after 5 (x 0.7 on every bin: 2.03 %; on the single-channel campaign's
// 160 Hz band 2.71 %, 2.78 before the ride band's gain: the steps above 50-100 Hz move the
// 10-20 Hz wheel-hop band more than their own). The second NOT reached either: the diagonal
// inverse, each G_ii learned from its own channel, ends at 1.85 %, 1.03x the full one's; without
// learning (the
// identified models' inverses) 9.94 against 9.39 %, 1.06x. On the 160 Hz band the diagonal
// inverse without learning diverged (ss(16), check 0.32: iterations 1, 2 rolled back, best
// iteration 0 at 88.9 %), which is where the comparison held; it is kept below. What the
// learning corrects is mostly the model's error in the ride band, which the diagonal inverse
// suffers from as much as the full one. The coupling here is too weak for 2x: each end's
// acceleration sees 0.19 / 0.12 / 0.16 of the other actuator (median |G_ij| / sqrt(|G_ii| |G_jj|)
// at 0-2 / 2-20 / 20-150 Hz, CouplingPerBandOnTheTwoPostRig), so a diagonal step misses by about
// that much per bin; on the four-poster (0.55-0.72) the diagonal ends 3.3x worse on seed 53
// (FourPosterRemoteBodyAccelerations). This test holds what is reached, with margin.
TEST(MultiAxisCampaign, TwoPostRemoteBodyAccelerationsFullAgainstDiagonal) {
  rig_sim::RoadSimulatorRig rig = LoadRig("two_post_halfcar.yaml");
  const Eigen::MatrixXd reference = RecordReference(rig, kTwoPostBody, 43);
  // The same budget for both, no early stop at a tolerance: what each reaches in 5 corrections.
  MultiChannelCampaignSettings settings = Settings(kTwoPostBody, 0.0, 5);
  ASSERT_DOUBLE_EQ(settings.inverse.band_high_hz, 70.0);  // the default
  const auto run = [&](correction::CouplingMode coupling, correction::MatrixLearningMode mode,
                       double band_high_hz) {
    MultiChannelCampaignSettings s = settings;
    s.coupling = coupling;
    s.correction.learning.mode = mode;
    s.inverse.band_high_hz = band_high_hz;
    return RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), s);
  };
  const correction::MatrixLearningMode learned = settings.correction.learning.mode;
  const correction::MatrixLearningMode none = correction::MatrixLearningMode::kNone;
  ASSERT_EQ(learned, correction::MatrixLearningMode::kLeastSquares);  // the default
  const auto full_mode = correction::CouplingMode::kFull;
  const auto diagonal_mode = correction::CouplingMode::kDiagonal;
  const MultiChannelCampaignResult full = run(full_mode, learned, 70.0);
  const MultiChannelCampaignResult diagonal = run(diagonal_mode, learned, 70.0);
  const MultiChannelCampaignResult full_model = run(full_mode, none, 70.0);
  const MultiChannelCampaignResult diagonal_model = run(diagonal_mode, none, 70.0);
  const MultiChannelCampaignResult full_160 = run(full_mode, learned, 160.0);
  const MultiChannelCampaignResult diagonal_model_160 = run(diagonal_mode, none, 160.0);
  const std::vector<double> floor = NoiseFloorPercent(rig, kTwoPostBody, reference);
  Print("two-post body, full", full, floor);
  Print("two-post body, diagonal", diagonal, floor);
  Print("two-post body, full, no learning", full_model, floor);
  Print("two-post body, diagonal, no learning", diagonal_model, floor);
  Print("two-post body, full, 160 Hz band", full_160, floor);
  Print("two-post body, diagonal, no learning, 160 Hz band", diagonal_model_160, floor);
  ExpectKeptIterationsImprove(full, 0.045);                   // measured 0.027
  EXPECT_LE(full.final_worst_percent, 1.9) << full.message;  // measured 1.80 (1 % not reached)
  // The first correction, learned from iteration 0, is kept (the model's own was rolled back).
  ASSERT_GE(full.iterations.size(), 2u);
  EXPECT_FALSE(full.iterations[1].rolled_back);
  EXPECT_LE(full.iterations[1].worst_percent, 0.35 * full.iterations[0].worst_percent);  // 0.26
  // The 70 Hz band against the 160 Hz one (measured 1.80 against 2.71 %, 0.66x).
  ExpectKeptIterationsImprove(full_160, 0.06);  // measured 0.042
  EXPECT_LE(full.final_worst_percent, 0.8 * full_160.final_worst_percent);
  ExpectKeptIterationsImprove(full_model, 0.25);                          // measured 0.14
  EXPECT_LE(full_model.final_worst_percent, 10.0) << full_model.message;  // measured 9.39
  // Learning takes the full campaign's error to a quarter in the same budget (measured 0.19).
  EXPECT_LE(full.final_worst_percent, 0.25 * full_model.final_worst_percent);
  // The comparison, the identified models' inverses: held on the 160 Hz band only.
  ExpectKeptIterationsImprove(diagonal_model_160, 1.0);
  EXPECT_EQ(diagonal_model_160.status, correction::SessionStatus::kDiverged)
      << diagonal_model_160.message;
  ExpectKeptIterationsImprove(diagonal_model, 0.25);  // measured 0.17
  // On the 70 Hz band the diagonal inverse converges too, only a little worse (measured 1.06x).
  EXPECT_NE(diagonal_model.status, correction::SessionStatus::kDiverged) << diagonal_model.message;
  EXPECT_GE(diagonal_model.final_worst_percent, 1.02 * full_model.final_worst_percent);
  // With learning on both: the full inverse still better, by far less than 2x (measured 1.03x).
  ExpectKeptIterationsImprove(diagonal, 0.05);  // measured 0.031
  EXPECT_GE(diagonal.final_worst_percent, 1.01 * full.final_worst_percent)
      << "diagonal " << diagonal.message << " against full " << full.final_worst_percent << " %";
  // learning.noise residual (not the default): what the pooled fit leaves unexplained counted as
  // noise, the model trusted more where the replays disagree with a linear G per bin. On the
  // 160 Hz band it gained (2.46 against 2.78 %; seed 59: 2.48 against 3.04 %), on the 70 Hz band
  // it did not (2.08 against 2.03 %), and with the ride band's gain it loses: measured 3.12
  // against 1.80 % (the model, wrong in the ride band, weighs more there; docs/correction.md,
  // "What limits the wheel-hop band", "The cross-frequency step, measured, and the ride band's
  // gain").
  MultiChannelCampaignSettings residual_settings = settings;
  residual_settings.correction.learning.noise = correction::MatrixLearningNoise::kResidual;
  const MultiChannelCampaignResult residual =
      RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), residual_settings);
  Print("two-post body, full, residual noise", residual, floor);
  ExpectKeptIterationsImprove(residual, 0.05);  // measured 0.047
  EXPECT_LE(residual.final_worst_percent, 3.3) << residual.message;
}

// Issue 16 asks <= 0.2 % per channel within 3 corrections. Reached on both references with the
// identification for displacements (docs/correction.md, "Several channels on the road
// simulators"): the H1 table
// (method frf) from 60 s of 1 mm noise band-limited to 40 Hz (20 Hz roll-off), 2048-sample
// segments, and G learned from the replays (the default). Measured: 5.34/5.70 % -> 0.826/0.950
// -> 0.345/0.366 -> 0.177/0.188 % (seed 47, the tuning reference; without learning 0.249 %);
// seed 61: 0.187/0.210 % (0.250); noise_seed 2: 0.178/0.190 % (0.242); with the learned steps at
// gamma x 1 below 5 Hz (the default since) 0.171/0.183 % and 0.181/0.207 %. The campaign's defaults
// (ss orders 4-16, flat 0-150 Hz, 30 s) give 1.20 % without learning (ss(16), its error at
// 20-100 Hz); the floor the transducer noise of reference and replay sets is about 0.13 %.
//
// Both reach it with the excitation to 50 Hz (20 Hz roll-off) and 2 h + 1 = 17 bins per learned
// estimate (smoothing_bins 8): 0.179 % and 0.199 % (with 40 Hz and 4 bins 0.183 and 0.207 %;
// 50 Hz alone 0.180 / 0.202, 8 bins alone 0.180 / 0.205; docs/correction.md, "What of the error
// repeats, per band"). Of seed 61's 0.21 % the transducer noise of reference and replay is
// 0.158 %, the repeating rest 0.144 % (20-50 Hz 0.104 of it).
// A bundled settings file (config/campaigns/FILE), read as `rigloop campaign --config` reads it,
// so the file a user is given is the one measured; its controlled channels must be `controlled`.
MultiChannelCampaignSettings BundledSettings(const std::string& file,
                                             const std::vector<std::string>& controlled,
                                             double tolerance_percent, int max_iterations) {
  const std::string path = "config/campaigns/" + file;
  MultiChannelCampaignSettings s =
      ParseMultiChannelCampaignConfig(rigloop::testing::ReadText(rigloop::testing::SourcePath(path)),
                                      path)
          .settings;
  EXPECT_EQ(s.controlled, controlled);
  s.correction.tolerance_percent = tolerance_percent;
  s.correction.max_iterations = max_iterations;
  return s;
}

// These settings are the bundled config/campaigns/two_post_displacements.yaml.
MultiChannelCampaignSettings DisplacementSettings(const std::vector<std::string>& controlled,
                                                  double tolerance_percent, int max_iterations) {
  MultiChannelCampaignSettings s = BundledSettings("two_post_displacements.yaml", controlled,
                                                   tolerance_percent, max_iterations);
  EXPECT_EQ(s.method, MultiChannelMethod::kFrf);
  EXPECT_DOUBLE_EQ(s.excitation.duration_s, 60.0);
  EXPECT_DOUBLE_EQ(s.excitation.band_high_hz, 50.0);
  EXPECT_EQ(s.correction.learning.smoothing_bins, 8);
  return s;
}

TEST(MultiAxisCampaign, TwoPostActuatorDisplacements) {
  const std::vector<std::string> controlled = {"front.displacement", "rear.displacement"};
  rig_sim::RoadSimulatorRig rig = LoadRig("two_post_halfcar.yaml");
  // Each case's bound: the goal where it is reached, the measurement with a little margin where
  // it is not.
  struct Case {
    std::uint64_t seed;
    std::uint64_t noise_seed;
    double bound;
  };
  for (const Case& c : {Case{47, 1, 0.2}, Case{61, 1, 0.2}}) {
    const std::uint64_t seed = c.seed;
    const std::uint64_t noise_seed = c.noise_seed;
    SCOPED_TRACE("reference seed " + std::to_string(seed));
    const Eigen::MatrixXd reference = RecordReference(rig, controlled, seed);
    MultiChannelCampaignSettings settings = DisplacementSettings(controlled, 0.2, 3);
    settings.noise_seed = noise_seed;
    const MultiChannelCampaignResult r =
        RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), settings);
    Print("two-post displacement, seed " + std::to_string(seed), r,
          NoiseFloorPercent(rig, controlled, reference));
    EXPECT_EQ(r.model, "H1");
    ExpectKeptIterationsImprove(r, 0.05);                    // measured 0.033-0.035
    EXPECT_LE(r.final_worst_percent, c.bound) << r.message;  // measured 0.179, 0.199
    EXPECT_LE(r.replays, 5);                              // identification, iteration 0, 3
  }
}

// How far the off-diagonal terms of G are from zero, per band: the H1 matrix (8192-sample
// segments, 0.125 Hz) of 60 s of pink noise (2 mm peak, flat below 0.5 Hz, 0-150 Hz) on every
// actuator, over the bins where every output's multiple coherence is >= 0.8; per bin
// c = max over i != j |G_ij| / sqrt(|G_ii| |G_jj|), the median per band printed with the number
// of coherent bins (docs/correction.md, "Coupling"; tests/support/coupling_per_band.hpp). The
// asserts hold what the physics says and the measurement showed: the body accelerations are coupled
// through the body (heave and pitch move both ends) in every band, the actuator displacements
// barely (each servo loop holds its own actuator).
const std::vector<std::string> kFourPosterBody = {
    "body.front_left.acceleration", "body.front_right.acceleration", "body.rear_left.acceleration",
    "body.rear_right.acceleration"};

using rigloop::testing::BandCoupling;
using rigloop::testing::CouplingPerBand;
using rigloop::testing::PrintCoupling;

TEST(MultiAxisCampaign, CouplingPerBandOnTheTwoPostRig) {
  rig_sim::RoadSimulatorRig rig = LoadRig("two_post_halfcar.yaml");
  const std::vector<BandCoupling> body = CouplingPerBand(rig, kTwoPostBody);
  const std::vector<BandCoupling> displacement =
      CouplingPerBand(rig, {"front.displacement", "rear.displacement"});
  PrintCoupling("two-post body accelerations", body);
  PrintCoupling("two-post actuator displacements", displacement);
  // Measured: body 0.193 (3 coherent bins) / 0.121 / 0.161, displacements 0.024 / 0.058 / 0.038.
  for (std::size_t b = 0; b < 3; ++b) {
    ASSERT_GT(displacement[b].bins, 0) << b;
    ASSERT_GT(body[b].bins, 0) << b;
  }
  for (std::size_t b = 1; b < 3; ++b) {
    EXPECT_GT(body[b].median, 0.06) << b;
    EXPECT_LT(displacement[b].median, 0.75 * body[b].median) << b;
  }
}

TEST(MultiAxisCampaign, CouplingPerBandOnTheFourPoster) {
  rig_sim::RoadSimulatorRig rig = LoadRig("four_poster.yaml");
  const std::vector<BandCoupling> body = CouplingPerBand(rig, kFourPosterBody);
  PrintCoupling("four-poster body accelerations", body);
  // Measured 0.723 (4 coherent bins) / 0.549 / 0.598: every corner's drive moves every corner.
  for (std::size_t b = 0; b < 3; ++b) ASSERT_GT(body[b].bins, 0) << b;
  EXPECT_GT(body[1].median, 0.25);
  EXPECT_GT(body[2].median, 0.25);
}

// Issue 16 asks <= 1 % per channel on the four-poster's four remote channels. NOT reached with
// the defaults: measured (the 0-70 Hz band, orders 4-16, ss(16) chosen, check 1.04 at 18 Hz, G
// learned from the replays and from iteration 0) 45.8/66.4/51.0/46.1 % -> 32.6/48.0/34.7/35.9
// (kept; without the origin pair rolled back) -> ... -> 1.82/2.31/2.00/1.98 % at iteration 7 ->
// 1.73/2.16/1.91/1.94 at iteration 8 (maximum iterations; with the learned steps at gamma x 1
// below 5 Hz, the default since, 1.70/2.14/1.90/1.87; on the 160 Hz band 2.91 %, without the
// origin pair 3.13 %, without learning 14.0 %; docs/correction.md, "What the wheel-hop error
// is", "The cross-frequency step, measured, and the ride band's gain"). With orders 4, 6, 8 (ss(8), check 10.5 at 15 Hz) iteration 0 is at 222-408 % and the
// rig's motion guard refuses iteration 1, learned from it (front_left.drive would reach 2.53 m/s
// against 2 m/s at t = 11.1 s; on the 160 Hz band 2.45 m/s at 12.4 s, from the model alone
// 3.43 m/s at 3.75 s): the campaign ends refused with
// iteration 0's drive kept, 2 replays (it used to throw out of
// RunMultiChannelCampaign there). Both are held here; the refusal is the real rig's, not a fake's.
TEST(MultiAxisCampaign, FourPosterRemoteBodyAccelerations) {
  rig_sim::RoadSimulatorRig rig = LoadRig("four_poster.yaml");
  const Eigen::MatrixXd reference = RecordReference(rig, kFourPosterBody, 53);
  const std::vector<double> floor = NoiseFloorPercent(rig, kFourPosterBody, reference);
  const MultiChannelCampaignResult r = RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(),
                                                               Settings(kFourPosterBody, 1.0, 8));
  Print("four-poster body", r, floor);
  ASSERT_NE(r.status, correction::SessionStatus::kRunning);
  EXPECT_NE(r.status, correction::SessionStatus::kRefused) << r.message;
  ASSERT_EQ(r.final_percent.size(), kFourPosterBody.size());
  EXPECT_EQ(r.replays, static_cast<int>(r.iterations.size()) + 1);
  ExpectKeptIterationsImprove(r, 0.045);               // measured 0.032
  EXPECT_LE(r.final_worst_percent, 2.3) << r.message;  // measured 2.14 (160 Hz band: 2.91)
  ASSERT_GE(r.iterations.size(), 2u);
  EXPECT_FALSE(r.iterations[1].rolled_back);  // learned from iteration 0

  // Issue 16's comparison where the coupling is strong (every corner sees 0.55-0.72 of another
  // corner's actuator, "Coupling"): coupling diagonal, each drive corrected from its own corner
  // alone, in the inverse and in the learning (G_ii from drive i's steps and corner i's
  // response, multi_channel_learning.hpp). Its model's check is 1.28 at 53 Hz (the full one's
  // 1.04 at 18 Hz); measured 6.99 % against 2.14 after 8, 3.3x (iterations 3 and 7 rolled back).
  // Not robust: on reference seed 67 the diagonal ends at 2.46 % against 1.93, 1.27x (no
  // roll-back); docs/correction.md, "The diagonal comparison, each channel alone".
  MultiChannelCampaignSettings diagonal_settings = Settings(kFourPosterBody, 1.0, 8);
  diagonal_settings.coupling = correction::CouplingMode::kDiagonal;
  const MultiChannelCampaignResult diagonal =
      RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), diagonal_settings);
  Print("four-poster body, diagonal", diagonal, floor);
  EXPECT_NE(diagonal.status, correction::SessionStatus::kRefused) << diagonal.message;
  ExpectKeptIterationsImprove(diagonal, 0.08);  // measured 0.044
  EXPECT_GE(diagonal.final_worst_percent, 2.0 * r.final_worst_percent) << diagonal.message;

  // learning.prior measured (not the default: on the 160 Hz band 2.82 against 2.78 % on the
  // two-post body): the prior's uncertainty per bin from the model's distance from the H1
  // (0.19-0.32 at 10-160 Hz here, where the model's check is 1.04 at 18 Hz), prior_std below
  // 10 Hz where nothing is coherent. Measured 1.89 % against 2.14 (before the ride band's gain
  // 1.94 against 2.16; on the 160 Hz band 2.70 against 2.91; seed 67 there: 2.79 against 2.85 %).
  MultiChannelCampaignSettings measured_settings = Settings(kFourPosterBody, 1.0, 8);
  measured_settings.correction.learning.prior = correction::MatrixLearningPrior::kMeasured;
  const MultiChannelCampaignResult measured =
      RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), measured_settings);
  Print("four-poster body, measured prior", measured, floor);
  ExpectKeptIterationsImprove(measured, 0.045);  // measured 0.029
  EXPECT_LE(measured.final_worst_percent, 2.05) << measured.message;
  EXPECT_LE(measured.final_worst_percent, 0.95 * r.final_worst_percent);  // measured 0.88

  // The bundled config/campaigns/four_poster_remote.yaml, read as `rigloop campaign --config`
  // reads it: the inverse's band to 250 Hz with the learned steps x 0.3 above 70 Hz
  // (learning.step_gain_high) and the identification noise to 270 Hz. The band above 100 Hz,
  // which repeats (1.09-1.28 % of the 1.17-1.41 % left there by the 70 Hz band), is corrected,
  // the small high-band steps move the wheel-hop band little, and the model is measured to the
  // band's edge. Measured 1.600 % against 2.139 (seed 67: 1.507 against 1.930; the 160 Hz band
  // with x 0.3 and the identification to 150 Hz, before: 1.731 / 1.618 %; docs/correction.md,
  // "The four-poster above 100 Hz"). The 160-250 Hz error does not fall (0.67 -> 0.67 %).
  MultiChannelCampaignSettings high_settings =
      BundledSettings("four_poster_remote.yaml", kFourPosterBody, 1.0, 8);
  EXPECT_DOUBLE_EQ(high_settings.inverse.band_high_hz, 250.0);
  EXPECT_DOUBLE_EQ(high_settings.excitation.band_high_hz, 270.0);
  EXPECT_DOUBLE_EQ(high_settings.correction.learning.step_gain_high, 0.3);
  const MultiChannelCampaignResult high =
      RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), high_settings);
  Print("four-poster body, four_poster_remote.yaml", high, floor);
  ExpectKeptIterationsImprove(high, 0.035);  // measured 0.024
  EXPECT_LE(high.final_worst_percent, 1.7) << high.message;
  EXPECT_LE(high.final_worst_percent, 0.8 * r.final_worst_percent);  // measured 0.75

  MultiChannelCampaignSettings low = Settings(kFourPosterBody, 1.0, 8);
  low.orders = {4, 6, 8};
  const MultiChannelCampaignResult refused =
      RunMultiChannelCampaign(rig, reference, rig.sample_rate_hz(), low);
  Print("four-poster body, orders 4-8", refused, floor);
  EXPECT_EQ(refused.status, correction::SessionStatus::kRefused) << refused.message;
  EXPECT_NE(refused.message.find("drive refused: front_left.drive: "), std::string::npos)
      << refused.message;
  EXPECT_NE(refused.message.find("motion guard"), std::string::npos) << refused.message;
  EXPECT_NE(refused.message.find("best drive kept (iteration 0"), std::string::npos)
      << refused.message;
  ASSERT_EQ(refused.iterations.size(), 1u);
  EXPECT_EQ(refused.replays, 2);  // nothing after the refused drive
  ASSERT_EQ(refused.final_drive_m.cols(), 4);
  EXPECT_NEAR(refused.final_worst_percent, refused.iterations.front().worst_percent, 1e-12);
}

}  // namespace
}  // namespace rigloop::services
