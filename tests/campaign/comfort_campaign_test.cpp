// Issue 16's diagonal comparison on the two-post road simulator with the channels a comfort test
// controls: the body accelerations on the seat rails of the driver and the rear passenger
// (config/rigs/two_post_halfcar.yaml's accelerometers.body_points), between the axles, where the
// front and the rear actuator both move each point through heave and pitch. The reference is
// recorded on the same rig model from a road-like displacement pair (multi_axis_campaign_test's
// seed 43: an exact drive exists). The full campaign's route (the linear one, or the vehicle
// model where the linear one does not reach 1 % in 5) against `coupling: diagonal`, the linear
// campaign with each channel corrected alone, the coupling ignored in its inverse and learning
// (docs/correction.md, "The seat rails: the diagonal comparison where the coupling is strong").
// Slow: every replay, the fit and every inner solve integrate the rig.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/vehicle_model.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/checked_road_rig.hpp"
#include "tests/support/coupling_per_band.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/support/vehicle_perturbation.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::CheckedRig;

const std::vector<std::string> kSeats = {"body.driver_seat.acceleration",
                                         "body.rear_seat.acceleration"};

class ComfortCampaign : public ::testing::Test {
 protected:
  void SetUp() override {
    rig_config_ = LoadRoadRigConfig(rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml"));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    rigloop::testing::RoadRecordingOptions recording;
    recording.duration_s = 20.0;
    recording.first_seed = 43;
    recording.peak_displacement_m = 0.025;
    reference_ = rigloop::testing::RecordRoads(rig, recording).Columns(kSeats);
    fs_ = rig.sample_rate_hz();
  }

  MultiChannelCampaignSettings Linear(correction::CouplingMode coupling) const {
    MultiChannelCampaignSettings s;
    s.controlled = kSeats;
    s.correction.tolerance_percent = 1.0;
    s.correction.max_iterations = 5;
    s.coupling = coupling;
    return s;
  }

  // vehicle_model_campaign_test's route: the nominal two-post (its seat points too) ±20 % (draw
  // 1), fitted on the first 10 s of the identification run with 6 linearisations.
  MultiChannelCampaignSettings VehicleModel(correction::CouplingMode coupling) const {
    MultiChannelCampaignSettings s = Linear(coupling);
    s.vehicle_model.model = CorrectionModel::kNonlinear;
    s.vehicle_model.file = "the nominal two-post, ±20 % (draw 1)";
    rig_sim::RoadSimulatorConfig wrong = rig_config_;
    rigloop::testing::PerturbRandomly(wrong, 0.2, 1);
    s.vehicle_model.start = wrong;
    s.vehicle_model.fit_duration_s = 10.0;
    s.vehicle_model.fit_linearisations = 6;
    s.vehicle_model.fit_threads = 2;
    return s;
  }

  MultiChannelCampaignResult Run(const std::string& name, const MultiChannelCampaignSettings& s) {
    rig_sim::RoadSimulatorRig rig(rig_config_);
    CheckedRig checked(rig);
    const MultiChannelCampaignResult r = RunMultiChannelCampaign(checked, reference_, fs_, s);
    std::cout << "[" << name << "] model " << r.model << ", " << r.convergence_check.message
              << "\n";
    for (const auto& it : r.iterations) {
      std::cout << "[" << name << "]   iteration " << it.index
                << (it.rolled_back ? " (rolled back)" : "") << ":";
      for (double e : it.metrics.rel_rms_error_percent) std::cout << " " << e;
      std::cout << "\n";
    }
    std::cout << "[" << name << "] " << r.message << ", " << r.replays << " replays\n";
    EXPECT_TRUE(checked.beyond_limits.empty()) << name << ": " << checked.beyond_limits.front();
    return r;
  }

  rig_sim::RoadSimulatorConfig rig_config_;
  Eigen::MatrixXd reference_;
  double fs_ = 0.0;
};

TEST_F(ComfortCampaign, CouplingPerBandOnTheSeatRails) {
  rig_sim::RoadSimulatorRig rig(rig_config_);
  const std::vector<rigloop::testing::BandCoupling> seats =
      rigloop::testing::CouplingPerBand(rig, kSeats);
  const std::vector<rigloop::testing::BandCoupling> ends = rigloop::testing::CouplingPerBand(
      rig, {"body.front.acceleration", "body.rear.acceleration"});
  rigloop::testing::PrintCoupling("two-post seat rails", seats);
  rigloop::testing::PrintCoupling("two-post body ends", ends);
  for (std::size_t b = 0; b < 3; ++b) ASSERT_GT(seats[b].bins, 0) << b;
}

TEST_F(ComfortCampaign, SeatRailsFullAgainstDiagonal) {
  const MultiChannelCampaignResult full = Run("linear, full", Linear(correction::CouplingMode::kFull));
  const MultiChannelCampaignResult diagonal =
      Run("linear, diagonal", Linear(correction::CouplingMode::kDiagonal));
  const MultiChannelCampaignResult model =
      Run("vehicle model, full", VehicleModel(correction::CouplingMode::kFull));
  const MultiChannelCampaignResult model_diagonal =
      Run("vehicle model, diagonal inner inverse", VehicleModel(correction::CouplingMode::kDiagonal));
  std::cout << "[ratio] linear diagonal / linear full " << diagonal.final_worst_percent / full.final_worst_percent
            << ", linear diagonal / vehicle model full "
            << diagonal.final_worst_percent / model.final_worst_percent << "\n";
}

}  // namespace
}  // namespace rigloop::services
