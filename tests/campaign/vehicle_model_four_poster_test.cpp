// correction.model nonlinear (services/campaign/vehicle_model.hpp; docs/correction.md, "The
// four-poster refitted on its replays, and the taper undone") on the CVODE four-poster: the four
// body-corner accelerations of road drives (seeds 53-56, 25 mm / 0.3 m/s, played on the rig
// itself, so an exact drive exists) corrected on a vehicle model made wrong by hand (the masses
// x 1.1, every damper slope x 0.8, the tyres x 0.8, the bulk modulus x 0.85) and fitted to the
// identification run (its first 5 s), the drives adding to the drive as played (the taper undone),
// the 160 Hz band with 10 Hz roll-offs: <= 1 % per channel within 5 corrections, and no played
// drive beyond its actuator's limits; the same on a second reference (seeds 61-64). Without the
// taper undone the route stopped at 1.09-1.15 % (by hand).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/vehicle_model.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/checked_road_rig.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

const std::vector<std::string> kBodyCorners = {
    "body.front_left.acceleration", "body.front_right.acceleration", "body.rear_left.acceleration",
    "body.rear_right.acceleration"};

using rigloop::testing::CheckedRig;

constexpr double kReference_s = 20.0;

// The four-poster with the hand-made errors of docs/correction.md's by-hand runs.
rig_sim::RoadSimulatorConfig HandMadeWrong(rig_sim::RoadSimulatorConfig c) {
  c.body.sprung_mass_kg *= 1.1;
  for (auto* axle : {&c.front, &c.rear}) {
    axle->unsprung_mass_kg *= 1.1;
    axle->tyre_stiffness_n_m *= 0.8;
    axle->damper.rebound_low_n_s_m *= 0.8;
    axle->damper.rebound_high_n_s_m *= 0.8;
    axle->damper.compression_low_n_s_m *= 0.8;
    axle->damper.compression_high_n_s_m *= 0.8;
  }
  c.actuator.oil.bulk_modulus_pa *= 0.85;
  return c;
}

// The by-hand route's campaign on the reference of road seeds first_seed..first_seed + 3 (one
// per actuator): <= 1 % per body corner within 5 corrections, no drive beyond its limits.
void CornersWithinOnePercent(std::uint64_t first_seed) {
  const rig_sim::RoadSimulatorConfig config =
      LoadRoadRigConfig(rigloop::testing::SourcePath("config/rigs/four_poster.yaml"));
  rig_sim::RoadSimulatorRig rig(config);
  // The by-hand route's drives: `rigloop reference --kind road --duration 20
  // --peak-displacement 0.025 --peak-velocity 0.3`, one seed per actuator (no rest: the
  // campaign's taper).
  rigloop::testing::RoadRecordingOptions recording;
  recording.duration_s = kReference_s;
  recording.rest_s = 0.0;
  recording.first_seed = first_seed;
  recording.seed_step = 1;
  recording.peak_displacement_m = 0.025;
  const Eigen::MatrixXd reference =
      rigloop::testing::RecordRoads(rig, recording).Columns(kBodyCorners);

  MultiChannelCampaignSettings s;
  s.controlled = kBodyCorners;
  // config/campaigns/four_poster_remote.yaml with the by-hand runs' 160 Hz band, its roll-offs
  // 10 Hz (L zero from 170 Hz, Q from 180: less of the correction above the band).
  s.excitation.band_high_hz = 270.0;
  s.inverse.band_high_hz = 160.0;
  s.inverse.transition_hz = 10.0;
  s.inverse.q_transition_hz = 10.0;
  s.correction.learning.step_gain_high = 0.3;
  s.correction.learning.step_gain_high_hz = 70.0;
  s.correction.tolerance_percent = 1.0;
  s.correction.stall_threshold = 0.0;
  s.correction.max_iterations = 5;
  s.vehicle_model.model = CorrectionModel::kNonlinear;
  s.vehicle_model.file = "the four-poster, hand-made wrong";
  s.vehicle_model.start = HandMadeWrong(config);
  // The first 5 s of the run (the by-hand route fits 10 s: 0.926 % there, at 160 s CPU against
  // this test's 105 s; docs/correction.md).
  s.vehicle_model.fit_duration_s = 5.0;
  s.vehicle_model.fit_linearisations = 6;
  s.vehicle_model.fit_threads = 2;

  CheckedRig checked(rig);
  const MultiChannelCampaignResult r =
      RunMultiChannelCampaign(checked, reference, rig.sample_rate_hz(), s);
  const std::string name = "[four-poster " + std::to_string(first_seed) + "] ";
  for (const auto& it : r.iterations) {
    std::cout << name << "iteration " << it.index << (it.rolled_back ? " (rolled back)" : "")
              << ":";
    for (double e : it.metrics.rel_rms_error_percent) std::cout << " " << e;
    std::cout << (it.clipped ? " (scaled or clipped)" : "") << "\n";
  }
  for (const ModelCorrectionRecord& m : r.model_corrections) {
    std::cout << name << "drive " << m.index << " from " << m.base << ", gain " << m.gain
              << ", inner " << m.inner_worst_percent << " %, mismatch";
    for (double e : m.mismatch_percent) std::cout << " " << e;
    std::cout << "\n";
  }
  std::cout << name << r.message << ", " << r.replays << " replays\n";
  EXPECT_EQ(r.status, correction::SessionStatus::kConverged) << r.message;
  ASSERT_FALSE(r.iterations.empty());
  EXPECT_LE(r.iterations.back().index, 5);
  ASSERT_EQ(r.final_percent.size(), kBodyCorners.size());
  for (double e : r.final_percent) EXPECT_LE(e, 1.0) << r.message;
  EXPECT_EQ(r.model_corrections.size(), r.iterations.size());  // every drive solved on M
  EXPECT_TRUE(checked.beyond_limits.empty()) << checked.beyond_limits.front();
  EXPECT_EQ(checked.plays, r.replays);
}

TEST(VehicleModelFourPoster, BodyCornersWithinOnePercentOnTheFittedModel) {
  CornersWithinOnePercent(53);
}

// A second reference, roads 61-64 (of three more measured, 57-60 0.875 %, 61-64 0.933 %, 65-68
// 0.872 %, each converged after 2 corrections; docs/correction.md): the one nearest 1 %.
TEST(VehicleModelFourPoster, BodyCornersWithinOnePercentOnASecondReference) {
  CornersWithinOnePercent(61);
}

}  // namespace
}  // namespace rigloop::services
