// The fixture of the process-graph tests: the bundled reference and default settings, the
// options of a graph campaign with real rigloop nodes on the loopback profile, and the same
// campaign run in process for comparison.
#pragma once

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/graph_campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class GraphFixture : public ::testing::Test {
 protected:
  // Campaign ids are prefix + tag, rig ids "rig-" + tag.
  explicit GraphFixture(std::string prefix) : prefix_(std::move(prefix)) {}

  void SetUp() override {
    reference_ = services::ReadReferenceCsv(SourcePath("config/references/road_profile_60s.csv"));
    settings_yaml_ = Slurp(SourcePath("config/campaigns/default.yaml"));
  }

  services::GraphCampaignOptions Options(const std::string& rig, int domain,
                                         const std::string& tag) const {
    services::GraphCampaignOptions options;
    options.campaign_id = prefix_ + tag;
    options.rig_id = "rig-" + tag;
    options.rig_file = SourcePath("config/rigs/" + rig + ".yaml");
    options.settings_yaml = settings_yaml_;
    options.reference_m = reference_.values;
    options.sample_rate_hz = reference_.sample_rate_hz;
    options.out_dir = TempDir(prefix_ + tag);
    options.dds_profile = SourcePath("config/dds/loopback.xml");
    options.dds_domain = domain;
    options.executable = RigloopExecutable();
    return options;
  }

  // The same campaign in one process (PlantRigPort + LocalIdentifier).
  services::CampaignResult InProcess(const std::string& rig, const std::string& tag) const {
    rig_sim::Msp25Config config = services::LoadRigConfig(SourcePath("config/rigs/" + rig + ".yaml"));
    config.rig_id = "rig-" + tag;
    rig_sim::Msp25Rig plant(config);
    services::PlantRigPort port(plant, "msp25-sim");
    services::LocalIdentifier identifier;
    services::CampaignSettings settings =
        services::ParseCampaignSettings(settings_yaml_, "default.yaml");
    settings.campaign_id = prefix_ + tag;
    services::CampaignRunner runner(port, identifier, settings);
    return runner.Run(reference_.values);
  }

  std::string prefix_;
  services::SignalCsv reference_;
  std::string settings_yaml_;
};

}  // namespace rigloop::testing
