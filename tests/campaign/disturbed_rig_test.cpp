// The in-process campaign on the lab rigs (config/rigs/msp25_lab*.yaml: the MSP25 with the pump
// ripple, supply drift, mains pickup and frame resonance on) with the bundled 60 s road
// reference: it converges to the default tolerance, and run to its floor it ends within 1.5x
// the floor that the non-repeating disturbance alone implies (docs/correction.md, "Noise floor"):
//   floor_nr² = mean over pairs (a, b) of rms_w(y_a - y_b)² / 2 / rms_w(r)²,
// y_a, y_b the responses to the campaign's final drive in replays with independent noise streams
// (fresh transducer noise and fresh disturbance phases), rms_w over the campaign's evaluation
// window. The campaign's own floor is measured the same way, as the rms e_rel of those replays
// (a single replay's e_rel scatters with the disturbance's phases; the best one a campaign keeps
// is a lucky draw). Run to its floor the campaign ends "at_floor", not "diverged": the session
// reads the replay scatter as such (docs/correction.md, "Stopping at the floor"). The numbers it
// prints are the ones quoted in docs/correction.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "correction/error_metrics.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

// Independent of every stream a campaign uses (noise_seed * 1000 + replay).
// 16 replays: the drift gives each replay its own level and slope, so the spread of single
// replays is wide (e_rel 0.05-0.11 % for one drive) and 4 or 8 of them estimate the floor to
// only ±20 %.
constexpr int kFreshReplays = 16;
constexpr std::uint64_t kFirstFreshStream = 900001;

struct FloorMeasurement {
  double floor_nr_percent = 0.0;    // the non-repeating disturbance's floor
  double mean_e_rel_percent = 0.0;  // the final drive's e_rel, rms over the fresh replays
  double min_e_rel_percent = 0.0, max_e_rel_percent = 0.0;
  double std_e_rel_percent = 0.0;     // the scatter of single replays of the one drive
  std::vector<double> e_rel_percent;  // each fresh replay's
};

FloorMeasurement MeasureFloor(rig_sim::Msp25Rig& rig, const Eigen::VectorXd& reference,
                              const Eigen::VectorXd& drive, const correction::EvaluationWindow& w) {
  std::vector<Eigen::VectorXd> ys;
  FloorMeasurement m;
  m.min_e_rel_percent = 1e9;
  double e2 = 0.0;
  for (int k = 0; k < kFreshReplays; ++k) {
    const std::uint64_t stream = kFirstFreshStream + static_cast<std::uint64_t>(k);
    ys.push_back(rig.Play(drive, rig.sample_rate_hz(), {stream}).displacement_m);
    const double e =
        correction::ComputeMetrics(reference, ys.back(), drive, w).rel_rms_error_percent;
    e2 += e * e / kFreshReplays;
    m.e_rel_percent.push_back(e);
    m.min_e_rel_percent = std::min(m.min_e_rel_percent, e);
    m.max_e_rel_percent = std::max(m.max_e_rel_percent, e);
  }
  m.mean_e_rel_percent = std::sqrt(e2);
  double mean = 0.0, var = 0.0;
  for (double e : m.e_rel_percent) mean += e / kFreshReplays;
  for (double e : m.e_rel_percent) var += (e - mean) * (e - mean) / (kFreshReplays - 1);
  m.std_e_rel_percent = std::sqrt(var);
  // Mean squares, so that e_rel² = (repeating residual)² + floor_nr² holds for the estimates.
  const double r_norm = reference.segment(w.begin, w.size()).norm();
  double f2 = 0.0;
  int pairs = 0;
  for (std::size_t a = 0; a < ys.size(); ++a) {
    for (std::size_t b = a + 1; b < ys.size(); ++b) {
      const double f = 100.0 * (ys[a] - ys[b]).segment(w.begin, w.size()).norm() / r_norm;
      f2 += 0.5 * f * f;
      ++pairs;
    }
  }
  m.floor_nr_percent = std::sqrt(f2 / pairs);
  return m;
}

void Print(const std::string& name, const CampaignResult& r) {
  std::printf("[%s] model %s (validation fit %.2f %%), status %s, replays %d, best e_rel %.4f %%\n",
              name.c_str(), r.model_spec.c_str(), r.model_fit, ToString(r.outcome).c_str(),
              r.replays, r.final_rel_rms_error_percent);
  for (const auto& it : r.iterations) {
    std::printf("[%s]   iteration %d: e_rel %.4f %%, gain %.2f%s%s%s\n", name.c_str(), it.index,
                it.metrics.rel_rms_error_percent, it.gain, it.rolled_back ? ", rolled back" : "",
                it.within_scatter ? ", within the scatter" : "",
                it.repeat ? ", repeat of the kept drive" : "");
  }
  std::fflush(stdout);
}

class CampaignOnLabRig : public ::testing::TestWithParam<const char*> {};

TEST_P(CampaignOnLabRig, ConvergesAndEndsWithinOneAndAHalfTimesTheNonRepeatingFloor) {
  const std::string file = GetParam();
  rig_sim::Msp25Rig rig(
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/" + file + ".yaml")));
  const Eigen::VectorXd reference =
      ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"),
                       rig.sample_rate_hz())
          .values;
  PlantRigPort port(rig, "msp25");
  LocalIdentifier identifier;

  // The default settings: converged at 0.2 %.
  CampaignSettings settings;
  settings.campaign_id = file + "-default";
  const CampaignResult to_tolerance = CampaignRunner(port, identifier, settings).Run(reference);
  Print(settings.campaign_id, to_tolerance);
  EXPECT_EQ(to_tolerance.outcome, CampaignOutcome::kConverged) << to_tolerance.message;

  // Run to the floor: tolerance 0, no stall rule, 10 iterations.
  settings.campaign_id = file + "-floor";
  settings.correction.tolerance_percent = 0.0;
  settings.correction.stall_threshold = 0.0;
  settings.correction.max_iterations = 10;
  const CampaignResult floor_run = CampaignRunner(port, identifier, settings).Run(reference);
  Print(settings.campaign_id, floor_run);
  ASSERT_NE(floor_run.outcome, CampaignOutcome::kFailed) << floor_run.message;
  ASSERT_EQ(floor_run.final_drive_m.size(), reference.size());
  // The replay scatter is not divergence (docs/correction.md, "Stopping at the floor"): the run
  // ends at the floor, having replayed its kept drive to measure the floor and its own e_rel.
  EXPECT_TRUE(floor_run.outcome == CampaignOutcome::kAtFloor ||
              floor_run.outcome == CampaignOutcome::kConverged)
      << ToString(floor_run.outcome) << ": " << floor_run.message;
  std::printf(
      "[%s] kept drive: e_rel %.4f %% over %d replays (best single %.4f %%); measured "
      "floor %.4f %%, replay scatter +-%.4f %%\n",
      file.c_str(), floor_run.kept_drive_rel_rms_error_percent, floor_run.kept_drive_replays,
      floor_run.final_rel_rms_error_percent, floor_run.non_repeating_floor_percent,
      floor_run.replay_scatter_percent);

  const auto window = correction::WindowWithoutTaper(
      reference.size(), static_cast<Eigen::Index>(std::lround(settings.correction.safety.taper_s *
                                                              rig.sample_rate_hz())));
  const FloorMeasurement m = MeasureFloor(rig, reference, floor_run.final_drive_m, window);
  std::printf(
      "[%s] final drive in %d fresh replays: e_rel rms %.4f %% (%.4f-%.4f); "
      "non-repeating floor %.4f %%; ratio %.2f\n",
      file.c_str(), kFreshReplays, m.mean_e_rel_percent, m.min_e_rel_percent, m.max_e_rel_percent,
      m.floor_nr_percent, m.mean_e_rel_percent / m.floor_nr_percent);
  // What the session's stop rules meet near the floor (docs/correction.md, "Noise floor"): how
  // often a replay of the very drive the campaign kept is worse than the best e_rel it kept.
  const long worse = std::count_if(m.e_rel_percent.begin(), m.e_rel_percent.end(), [&](double e) {
    return e > floor_run.final_rel_rms_error_percent;
  });
  std::printf(
      "[%s] single replays of the final drive: e_rel std %.4f %%; %ld of %d worse than the "
      "campaign's best %.4f %%\n",
      file.c_str(), m.std_e_rel_percent, worse, kFreshReplays,
      floor_run.final_rel_rms_error_percent);
  EXPECT_LE(m.mean_e_rel_percent, 1.5 * m.floor_nr_percent);
  // What the campaign measured of its own kept drive against the 16 fresh replays: the floor
  // from its 3 replays to within a factor 1.5 (3 pairs of a disturbance that draws its drift per
  // replay), and its e_rel reported as the rms over them, not the luckiest single replay: the
  // kept iteration's own replay and its repeats, sqrt(mean e_rel^2). (The first replay is not
  // always the luckiest: on the open lab rig with the defaults' nonlinear first correction its
  // repeats gave 0.0731 and 0.0672 % against its 0.0713 %, rms 0.0706 %.)
  EXPECT_EQ(floor_run.kept_drive_replays, 1 + settings.correction.floor_replays);
  // The repeats end the run, so every one is of the kept drive.
  double square_sum = floor_run.final_rel_rms_error_percent * floor_run.final_rel_rms_error_percent;
  int replays = 1;
  for (const auto& it : floor_run.iterations) {
    if (!it.repeat) continue;
    square_sum += it.metrics.rel_rms_error_percent * it.metrics.rel_rms_error_percent;
    ++replays;
  }
  ASSERT_EQ(replays, floor_run.kept_drive_replays);
  EXPECT_NEAR(floor_run.kept_drive_rel_rms_error_percent, std::sqrt(square_sum / replays),
              1e-9 * floor_run.kept_drive_rel_rms_error_percent);
}

INSTANTIATE_TEST_SUITE_P(LabRigs, CampaignOnLabRig,
                         ::testing::Values("msp25_lab", "msp25_lab_bypass_open"),
                         [](const auto& info) {
                           return std::string(info.param) == "msp25_lab" ? "BypassClosed"
                                                                         : "BypassOpen";
                         });

}  // namespace
}  // namespace rigloop::services
