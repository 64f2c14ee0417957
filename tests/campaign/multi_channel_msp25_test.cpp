// The multi-channel campaign as its own 1 x 1 case on the simulated MSP25 (CVODE), through
// rig_sim::SingleChannelAdapter, against the single-channel campaign on the same rig, reference
// and noise streams (issue 16: "must give a result comparable to the single-channel campaign").
// Both without learning from the replays (the single-channel secant and the multi-channel
// learning are compared elsewhere). The numbers it prints are those of docs/correction.md,
// "Several channels".
#include <cstdio>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "rig_sim/multi_channel_plant.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/reference_csv.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

rig_sim::Msp25Config ClosedRig() {
  rig_sim::Msp25Config config;
  config.rig_id = "msp25-sim-bypass-closed";
  config.damper.present = true;
  return config;
}

void PrintSingle(const char* name, const CampaignResult& r) {
  std::printf("[%s] model %s, %s, best %.4f %%; e_rel", name, r.model_spec.c_str(),
              ToString(r.outcome).c_str(), r.final_rel_rms_error_percent);
  for (const auto& it : r.iterations) std::printf(" %.4f", it.metrics.rel_rms_error_percent);
  std::printf("\n");
}

void PrintMulti(const char* name, const MultiChannelCampaignResult& r) {
  std::printf("[%s] model %s, %s; %s; e_rel", name, r.model.c_str(), r.message.c_str(),
              r.convergence_check.message.c_str());
  for (const std::string& c : r.candidates) std::printf(" [%s]", c.c_str());
  for (const auto& it : r.iterations) std::printf(" %.4f", it.metrics.rel_rms_error_percent[0]);
  std::printf("\n");
  std::fflush(stdout);
}

CampaignResult RunSingle(const Eigen::VectorXd& r, CorrectionMethod method) {
  rig_sim::Msp25Rig rig(ClosedRig());
  PlantRigPort port(rig, "msp25");
  LocalIdentifier identifier;
  CampaignSettings settings;
  settings.campaign_id = "single";
  settings.method = method;
  settings.correction.learning.mode = correction::LearningMode::kNone;
  settings.correction.max_iterations = 6;
  CampaignRunner runner(port, identifier, settings);
  return runner.Run(r);
}

MultiChannelCampaignResult RunMulti(const Eigen::VectorXd& r, MultiChannelMethod method) {
  rig_sim::SingleChannelAdapter rig(std::make_shared<rig_sim::Msp25Rig>(ClosedRig()));
  MultiChannelCampaignSettings settings;
  settings.controlled = {"displacement"};
  settings.method = method;
  // Orders 4, 6, 8, 12, 16 (the default), the one whose inverse contracts best against the H1
  // chosen.
  settings.correction.max_iterations = 6;
  // The controlled channel is the drive's own displacement: u_0 as the single-channel session's.
  settings.correction.initial_around_reference = true;
  settings.correction.learning.mode = correction::MatrixLearningMode::kNone;
  // The single-channel campaign's band (the multi-channel default stops at 70 Hz for the road
  // simulators' remote channels): this compares the inverses on the same band.
  settings.inverse.band_high_hz = 160.0;
  return RunMultiChannelCampaign(rig, r, rig.sample_rate_hz(), settings);
}

// The same H1 path on both sides (the 1 x 1 H1 matrix is the single-channel H1, the 1 x 1
// inverse the single-channel inverse, the same excitation seed and noise streams): the same
// campaign, iteration by iteration, up to the H1 bins that only the multi-channel weight masks
// (unexcited bins beyond the excitation's 170 Hz edge, where the single-channel coherence is a
// ratio of rounding errors). Measured: 4.4564 0.4130 0.2226 0.1727 % on both sides, to the 4
// digits printed; 0.5 % relative allowed for those bins.
TEST(MultiChannelCampaignOnMsp25, TheOneByOneH1CampaignIsTheSingleChannelFrfCampaign) {
  const Eigen::VectorXd r =
      ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"),
                       1024.0)
          .values;
  const CampaignResult single = RunSingle(r, CorrectionMethod::kFrf);
  const MultiChannelCampaignResult multi = RunMulti(r, MultiChannelMethod::kFrf);
  PrintSingle("single frf", single);
  PrintMulti("multi frf", multi);
  EXPECT_EQ(ToString(single.outcome), ToString(multi.status));
  ASSERT_EQ(multi.iterations.size(), single.iterations.size());
  for (std::size_t i = 0; i < single.iterations.size(); ++i) {
    const double a = single.iterations[i].metrics.rel_rms_error_percent;
    const double b = multi.iterations[i].metrics.rel_rms_error_percent[0];
    EXPECT_NEAR(b, a, 0.005 * a) << "iteration " << i;
  }
}

// The parametric paths: MIMO state-space models (ss, ssest) of orders 4-16, the one chosen by
// the convergence check, against the single-channel campaign's choice among its six candidates
// by validation fit (arx:10,6,1 on this rig).
TEST(MultiChannelCampaignOnMsp25, TheOneByOneStateSpaceCampaignConvergesAsTheSingleChannelOne) {
  const Eigen::VectorXd r =
      ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"),
                       1024.0)
          .values;
  const CampaignResult single = RunSingle(r, CorrectionMethod::kParametric);
  PrintSingle("single parametric", single);
  for (MultiChannelMethod method : {MultiChannelMethod::kSubspace, MultiChannelMethod::kPem}) {
    const MultiChannelCampaignResult multi = RunMulti(r, method);
    PrintMulti(method == MultiChannelMethod::kSubspace ? "multi ss" : "multi ssest", multi);
    EXPECT_EQ(multi.status, correction::SessionStatus::kConverged) << multi.message;
    EXPECT_LE(multi.iterations.back().index, single.iterations.back().index + 1);
    EXPECT_LE(multi.final_worst_percent, 1.5 * single.final_rel_rms_error_percent);
  }
}

}  // namespace
}  // namespace rigloop::services
