// The campaign as the DDS process graph: rig-sim, identifier and corrector started as real
// rigloop processes on the loopback profile by RunGraphCampaign, against the same campaign in
// process (PlantRigPort + LocalIdentifier). Same seeds, so the two must agree: the same number
// of iterations and the same final error (acceptance: within 0.01 percentage points).
// Domain ids 50-54 belong to this file.
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/graph_campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "services/logging.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::SourcePath;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class GraphCampaign : public ::testing::Test {
 protected:
  void SetUp() override {
    reference_ = ReadReferenceCsv(SourcePath("config/references/road_profile_60s.csv"));
    settings_yaml_ = Slurp(SourcePath("config/campaigns/default.yaml"));
  }

  GraphCampaignOptions Options(const std::string& rig, int domain, const std::string& tag) {
    GraphCampaignOptions options;
    options.campaign_id = "graph-" + tag;
    options.rig_id = "rig-" + tag;
    options.rig_file = SourcePath("config/rigs/" + rig + ".yaml");
    options.settings_yaml = settings_yaml_;
    options.reference_m = reference_.values;
    options.sample_rate_hz = reference_.sample_rate_hz;
    options.out_dir = rigloop::testing::TempDir("graph_" + tag);
    options.dds_profile = SourcePath("config/dds/loopback.xml");
    options.dds_domain = domain;
    options.executable = rigloop::testing::RigloopExecutable();
    return options;
  }

  SignalCsv reference_;
  std::string settings_yaml_;
};

TEST_F(GraphCampaign, ProcessesModeAgreesWithInProcess) {
  // In process.
  rig_sim::Msp25Config config = LoadRigConfig(SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  config.rig_id = "rig-agree";
  rig_sim::Msp25Rig rig(config);
  PlantRigPort rig_port(rig, "msp25-sim");
  LocalIdentifier identifier;
  CampaignSettings settings = ParseCampaignSettings(settings_yaml_, "default.yaml");
  settings.campaign_id = "graph-agree";
  CampaignRunner runner(rig_port, identifier, settings);
  const CampaignResult local = runner.Run(reference_.values);
  ASSERT_FALSE(local.iterations.empty()) << local.message;

  // As the process graph.
  std::ostringstream progress;
  const GraphCampaignOptions options = Options("msp25_bypass_closed", 50, "agree");
  const CampaignStatusRecord graph = RunGraphCampaign(options, progress, Logger("test"));
  ASSERT_TRUE(graph.finished);
  ASSERT_NE(graph.state, CampaignState::kFailed) << graph.message;
  EXPECT_EQ(ToString(graph.state), local.status);
  EXPECT_EQ(graph.model_spec, local.model_spec);
  EXPECT_EQ(graph.replays, static_cast<std::uint32_t>(local.replays));
  EXPECT_EQ(graph.iteration, static_cast<std::uint32_t>(local.iterations.back().index));
  EXPECT_NEAR(graph.rel_rms_error_percent, local.final_rel_rms_error_percent, 0.01);
  // One progress line per iteration, as in process.
  std::size_t lines = 0;
  for (char c : progress.str()) lines += c == '\n';
  EXPECT_EQ(lines, local.iterations.size()) << progress.str();
  // The corrector persisted the campaign directory.
  namespace fs = std::filesystem;
  for (const char* file : {"summary.json", "drive_final.csv", "model.json",
                           "iterations/000_drive.csv", "iterations/000_response.csv"}) {
    EXPECT_TRUE(fs::exists(options.out_dir + "/" + file)) << file;
  }
}

}  // namespace
}  // namespace rigloop::services
