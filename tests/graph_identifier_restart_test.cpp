// The identifier node killed while it fits (issue "Reliability", finding 4: it restarted at once
// but the campaign re-sent its request only after the 300 s response timeout, 307 s in all). The
// restarted node joins the request topic, the campaign sees the new reader and sends the request
// again at once: the campaign ends as an uninterrupted one, within seconds of the kill.
// Domain 75 belongs to this file.
#include <signal.h>

#include <chrono>
#include <future>
#include <sstream>

#include <gtest/gtest.h>

#include "services/logging.hpp"
#include "tests/support/graph_fixture.hpp"
#include "tests/support/process.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::FindProcess;
using rigloop::testing::Slurp;
using rigloop::testing::WaitForText;
using std::chrono::seconds;

class GraphIdentifierRestart : public rigloop::testing::GraphFixture {
 protected:
  GraphIdentifierRestart() : GraphFixture("idkill-") {}
};

TEST_F(GraphIdentifierRestart, IdentifierKilledWhileFittingIsAskedAgainAtOnce) {
  const CampaignResult uninterrupted = InProcess("msp25_bypass_closed", "id");
  const GraphCampaignOptions options = Options("msp25_bypass_closed", 75, "id");
  std::ostringstream progress;
  auto campaign = std::async(std::launch::async, [&] {
    return RunGraphCampaign(options, progress, Logger("test"));
  });
  const std::string identifier_log = options.out_dir + "/logs/identifier.log";
  ASSERT_TRUE(WaitForText(identifier_log, "fitting ", seconds(300))) << Slurp(identifier_log);
  // This build's identifier only: another suite on the host may run the same test.
  const pid_t identifier = FindProcess(
      {rigloop::testing::RigloopExecutable(), "node", "identifier", "--dds-domain", "75"});
  ASSERT_GT(identifier, 0);
  const auto killed = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(identifier, SIGKILL), 0);

  // The whole rest of the campaign (fit again, about 10 corrections) on a loaded machine; the
  // old behaviour needed the 300 s response timeout for the re-send alone.
  ASSERT_EQ(campaign.wait_for(seconds(280)), std::future_status::ready)
      << "the request was not re-sent before the response timeout";
  const CampaignStatusRecord status = campaign.get();
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  std::printf("campaign finished %.1f s after the identifier was killed\n", took);
  ASSERT_NE(status.outcome, CampaignOutcome::kFailed) << status.message;
  EXPECT_EQ(status.outcome, uninterrupted.outcome);
  EXPECT_NEAR(status.rel_rms_error_percent, uninterrupted.final_rel_rms_error_percent, 1e-9);
  const std::string corrector = Slurp(options.out_dir + "/logs/corrector.log");
  EXPECT_NE(corrector.find("an identifier node joined while request 1 was being fitted"),
            std::string::npos)
      << corrector;
  EXPECT_NE(corrector.find("re-sending identification request 1"), std::string::npos);
}

}  // namespace
}  // namespace rigloop::services
