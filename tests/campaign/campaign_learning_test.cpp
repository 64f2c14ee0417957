// Acceptance of learning from every replay (correction.learning, docs/correction.md "Learning
// from every replay") on the three bundled rig configs, read from config/rigs/ as
// `rigloop campaign --rig` reads them, with references the defaults were not tuned on (road
// profiles of seeds 3, 5 and 7, 40 s, 25 mm peak; a 1-100 Hz, 2 mm sweep), as
// scripts/correction-study makes them. In process, seeded, deterministic; each campaign runs 6
// corrections with tolerance 0 so that the floor is seen. The numbers printed are the ones in
// docs/correction.md.
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

#include <gtest/gtest.h>

#include "correction/reference_synthesis.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

struct Case {
  std::string rig;        // config/rigs/<rig>.yaml
  std::string reference;  // a road seed, or "sweep"
};

// gtest prints the parameter in test names and failures.
void PrintTo(const Case& c, std::ostream* os) { *os << c.rig << ", reference " << c.reference; }

Eigen::VectorXd Reference(const std::string& kind, double rate_hz) {
  if (kind == "sweep") {
    correction::SweepReferenceOptions o;
    o.duration_s = 40.0;
    o.sample_rate_hz = rate_hz;
    return correction::SynthesizeSweepReference(o);  // 1-100 Hz, 2 mm
  }
  correction::RoadReferenceOptions o;
  o.duration_s = 40.0;
  o.sample_rate_hz = rate_hz;
  o.seed = std::stoull(kind);
  o.peak_displacement_m = 0.025;
  return correction::SynthesizeRoadReference(o);
}

CampaignResult RunCampaign(const Case& c, correction::LearningMode mode) {
  rig_sim::Msp25Rig rig(LoadRigConfig(rigloop::testing::SourcePath("config/rigs/" + c.rig + ".yaml")));
  PlantRigPort port(rig, "msp25");
  LocalIdentifier identifier;
  CampaignSettings settings;
  settings.campaign_id = c.rig + "-" + c.reference + "-" + correction::ToString(mode);
  settings.correction.learning.mode = mode;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.stall_threshold = 0.0;
  settings.correction.max_iterations = 6;
  CampaignRunner runner(port, identifier, settings);
  const CampaignResult r = runner.Run(Reference(c.reference, rig.sample_rate_hz()));
  std::printf("[%s] %s, model %s:", settings.campaign_id.c_str(), ToString(r.outcome).c_str(),
              r.model_spec.c_str());
  for (const auto& it : r.iterations) {
    std::printf(it.rolled_back ? " (%.3f)" : " %.3f", it.metrics.rel_rms_error_percent);
  }
  std::printf(" %%; best %.4f %% = %.2fx the noise floor %.4f %%\n", r.final_rel_rms_error_percent,
              r.final_rel_rms_error_percent / r.noise_floor_percent, r.noise_floor_percent);
  std::fflush(stdout);
  return r;
}

// First correction iteration (index >= 1) at or below `threshold`, or -1.
int CorrectionsTo(const CampaignResult& r, double threshold) {
  for (const auto& it : r.iterations) {
    if (!it.rolled_back && it.metrics.rel_rms_error_percent <= threshold) return it.index;
  }
  return -1;
}

class LearningOnRoad : public ::testing::TestWithParam<Case> {};

// Every rig, three unseen road references: 0.2 % within 3 corrections (measured: 2 on the closed
// and open rigs, 3 without specimen, where iteration 2 ends at 0.215 %), and the best of 6
// corrections within 1.6x the noise floor (measured 1.25-1.53x).
TEST_P(LearningOnRoad, ReachesTwoTenthsPercentAndNearlyTheNoiseFloor) {
  const CampaignResult r = RunCampaign(GetParam(), correction::LearningMode::kSecant);
  ASSERT_EQ(r.outcome, CampaignOutcome::kMaxIterations) << r.message;
  const int to = CorrectionsTo(r, 0.2);
  EXPECT_GE(to, 1);
  EXPECT_LE(to, 3);
  ASSERT_GT(r.noise_floor_percent, 0.0);
  EXPECT_LE(r.final_rel_rms_error_percent, 1.6 * r.noise_floor_percent);
}

INSTANTIATE_TEST_SUITE_P(
    EveryRigThreeSeeds, LearningOnRoad,
    ::testing::Values(Case{"msp25_bypass_closed", "3"}, Case{"msp25_bypass_closed", "5"},
                      Case{"msp25_bypass_closed", "7"}, Case{"msp25_bypass_open", "3"},
                      Case{"msp25_bypass_open", "5"}, Case{"msp25_bypass_open", "7"},
                      Case{"msp25_no_specimen", "3"}, Case{"msp25_no_specimen", "5"},
                      Case{"msp25_no_specimen", "7"}),
    [](const auto& info) { return info.param.rig.substr(6) + "_seed" + info.param.reference; });

class LearningAgainstNone : public ::testing::TestWithParam<Case> {};

// Learning against the model's inverse alone on the same rig and reference: identical up to the
// first learned correction (iteration 2), then lower. On the nonlinear rigs (bypass closed, no
// specimen) the best of 6 corrections is at most 0.7 times the one without learning (measured
// 0.36-0.58 on road references, 0.52 on the closed rig's sweep); on the open rig, where the
// model alone already reaches 1.2x the noise floor, learning costs nothing (<= 1.1 times).
TEST_P(LearningAgainstNone, EndsLowerOnTheNonlinearRigs) {
  const CampaignResult none = RunCampaign(GetParam(), correction::LearningMode::kNone);
  const CampaignResult secant = RunCampaign(GetParam(), correction::LearningMode::kSecant);
  ASSERT_GE(none.iterations.size(), 3u);
  ASSERT_GE(secant.iterations.size(), 3u);
  EXPECT_EQ(none.iterations[1].metrics.rel_rms_error_percent,
            secant.iterations[1].metrics.rel_rms_error_percent);
  const double ratio = secant.final_rel_rms_error_percent / none.final_rel_rms_error_percent;
  if (GetParam().rig == "msp25_bypass_open") {
    EXPECT_LE(ratio, 1.1);
  } else {
    EXPECT_LE(ratio, 0.7);
  }
}

INSTANTIATE_TEST_SUITE_P(
    OneSeedPerRigAndASweep, LearningAgainstNone,
    ::testing::Values(Case{"msp25_bypass_closed", "3"}, Case{"msp25_bypass_open", "3"},
                      Case{"msp25_no_specimen", "3"}, Case{"msp25_bypass_closed", "sweep"}),
    [](const auto& info) { return info.param.rig.substr(6) + "_" + info.param.reference; });

}  // namespace
}  // namespace rigloop::services
