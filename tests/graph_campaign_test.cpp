// The campaign as the DDS process graph: rig-sim, identifier and corrector started as real
// rigloop processes on the loopback profile by RunGraphCampaign, against the same campaign in
// process (PlantRigPort + LocalIdentifier). Same seeds, so the two must agree: the same number
// of iterations and the same final error (acceptance: within 0.01 percentage points).
// Domain ids 50-54 belong to this file.
#include <signal.h>

#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "services/logging.hpp"
#include "tests/support/graph_fixture.hpp"

namespace rigloop::services {
namespace {

class GraphCampaign : public rigloop::testing::GraphFixture {
 protected:
  GraphCampaign() : GraphFixture("graph-") {}
};

TEST_F(GraphCampaign, ProcessesModeAgreesWithInProcess) {
  const CampaignResult local = InProcess("msp25_bypass_closed", "agree");
  ASSERT_FALSE(local.iterations.empty()) << local.message;

  // As the process graph.
  std::ostringstream progress;
  const GraphCampaignOptions options = Options("msp25_bypass_closed", 50, "agree");
  const CampaignStatusRecord graph = RunGraphCampaign(options, progress, Logger("test"));
  ASSERT_TRUE(graph.finished);
  ASSERT_NE(graph.outcome, CampaignOutcome::kFailed) << graph.message;
  EXPECT_EQ(graph.outcome, local.outcome);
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
