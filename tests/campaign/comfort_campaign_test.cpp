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
#include "tests/support/campaign_print.hpp"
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
    rig_config_ =
        LoadRoadRigConfig(rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml"));
    rig_sim::RoadSimulatorRig rig(rig_config_);
    reference_ =
        rigloop::testing::RecordRoads(rig, rigloop::testing::RemoteRoads43()).Columns(kSeats);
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
    rigloop::testing::PrintCampaign(name, r);
    EXPECT_TRUE(checked.beyond_limits.empty()) << name << ": " << checked.beyond_limits.front();
    return r;
  }

  rig_sim::RoadSimulatorConfig rig_config_;
  Eigen::MatrixXd reference_;
  double fs_ = 0.0;
};

// The coupling per band on the seat rails against the body ends' (docs/correction.md,
// "Coupling"). Measured: seat rails 0.748 (3 coherent bins) / 0.902 (133) / 0.878 (555) at 0-2 /
// 2-20 / 20-150 Hz, the body ends 0.193 / 0.121 / 0.161 (the same 60 s of pink noise): between
// the axles each seat sees about as much of the other actuator as of its own (the driver's seat,
// 0.20 m behind the centre of gravity, more of the rear's: heave and pitch both move it).
TEST_F(ComfortCampaign, CouplingPerBandOnTheSeatRails) {
  rig_sim::RoadSimulatorRig rig(rig_config_);
  const std::vector<rigloop::testing::BandCoupling> seats =
      rigloop::testing::CouplingPerBand(rig, kSeats);
  const std::vector<rigloop::testing::BandCoupling> ends =
      rigloop::testing::CouplingPerBand(rig, {"body.front.acceleration", "body.rear.acceleration"});
  rigloop::testing::PrintCoupling("two-post seat rails", seats);
  rigloop::testing::PrintCoupling("two-post body ends", ends);
  for (std::size_t b = 0; b < 3; ++b) {
    ASSERT_GT(seats[b].bins, 0) << b;
    EXPECT_GT(seats[b].median, 0.6) << b;
  }
  for (std::size_t b = 1; b < 3; ++b) EXPECT_GT(seats[b].median, 3.0 * ends[b].median) << b;
}

// Issue 16's acceptance on the seat rails. The full route: the linear campaign (the defaults,
// learning G from the replays) does not reach 1 % in 5 here, so the vehicle model's route
// (vehicle_model_campaign_test's model and fit); against it `coupling: diagonal`, each channel
// corrected alone (L and the learned G diagonal: n single-channel corrections side by side), the
// same reference, tolerance and budget. Measured (seed 43; worst e_rel per iteration, %):
//   linear, full      58.67 -> 15.42 -> 7.18 -> 4.15 -> 2.74 -> 2.00 (max iterations; ss(8),
//                     check 0.57 at 50 Hz)
//   linear, diagonal  152.9 -> 42.10 -> 19.87 -> 11.83 -> 7.81 -> 5.39 (max iterations; its
//                     check 2.01 at 65 Hz: it may not converge there)
//   vehicle model     7.66 -> 1.37 -> 0.858 / 0.626 (converged after 2 corrections, 4 replays)
// so the diagonal ends 6.3x worse than the full route, 2.7x worse than the linear full one.
// (The vehicle model with a diagonal inner inverse, not run here: 0.844 / 0.614 % after 2, as
// good as the full one: M carries the coupling, so it is not the coupling ignored.) Reference
// seed 59, by hand: 1.99 %, 5.54 % and 0.894 / 0.670 % after 4 (one roll-back): 6.2x and 2.8x.
// About 45 s CPU (the three campaigns and the reference; docs/correction.md, "The seat rails").
TEST_F(ComfortCampaign, SeatRailsFullWithinOnePercentDiagonalAtLeastTwiceWorse) {
  const MultiChannelCampaignResult linear =
      Run("linear, full", Linear(correction::CouplingMode::kFull));
  const MultiChannelCampaignResult diagonal =
      Run("linear, diagonal", Linear(correction::CouplingMode::kDiagonal));
  const MultiChannelCampaignResult model =
      Run("vehicle model, full", VehicleModel(correction::CouplingMode::kFull));
  std::cout << "[ratio] diagonal / vehicle model "
            << diagonal.final_worst_percent / model.final_worst_percent
            << ", diagonal / linear full "
            << diagonal.final_worst_percent / linear.final_worst_percent << "\n";
  // Why the vehicle model's route: the linear one ends above 1 % (measured 2.00).
  EXPECT_NE(linear.status, correction::SessionStatus::kConverged) << linear.message;
  EXPECT_GT(linear.final_worst_percent, 1.0) << linear.message;
  EXPECT_LE(linear.final_worst_percent, 2.2) << linear.message;
  // The full route: every channel <= 1 % within 5 corrections (measured 0.858 / 0.626 after 2).
  EXPECT_EQ(model.status, correction::SessionStatus::kConverged) << model.message;
  ASSERT_FALSE(model.iterations.empty());
  EXPECT_LE(model.iterations.back().index, 5);
  for (double e : model.final_percent) EXPECT_LE(e, 1.0) << model.message;
  // The coupling ignored: not converged, at least 2x worse than the full route (measured 6.3x)
  // and than the linear full campaign (2.7x).
  EXPECT_NE(diagonal.status, correction::SessionStatus::kConverged) << diagonal.message;
  EXPECT_GE(diagonal.final_worst_percent, 2.0 * model.final_worst_percent) << diagonal.message;
  EXPECT_GE(diagonal.final_worst_percent, 2.0 * linear.final_worst_percent) << diagonal.message;
}

}  // namespace
}  // namespace rigloop::services
