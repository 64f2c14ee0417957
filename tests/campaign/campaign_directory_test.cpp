// The campaign directory's guarantees that do not need a rig: one writer at a time (flock on
// DIR/.lock, naming the holder), and a failed result never written over a directory that can be
// resumed (issue 11, finding 7: a killed campaign's corrector wrote an empty "failed" summary).
#include <filesystem>

#include <gtest/gtest.h>

#include "services/campaign/campaign_directory.hpp"
#include "services/io/atomic_file.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

namespace fs = std::filesystem;

TEST(CampaignDirectoryLock, ASecondWriterIsRefusedWithTheHolderNamed) {
  const std::string dir = rigloop::testing::TempDir("campaign_directory_lock");
  EXPECT_EQ(CampaignDirectoryLock::Holder(dir), "");
  {
    CampaignDirectory first(dir, 1024.0, nullptr, LockHolder("first-campaign"));
    EXPECT_NE(CampaignDirectoryLock::Holder(dir).find("campaign first-campaign, pid "),
              std::string::npos)
        << CampaignDirectoryLock::Holder(dir);
    try {
      CampaignDirectory second(dir, 1024.0, nullptr, LockHolder("second-campaign"));
      ADD_FAILURE() << "a second writer of " << dir << " was not refused";
    } catch (const DirectoryInUse& e) {
      EXPECT_NE(std::string(e.what()).find("first-campaign"), std::string::npos) << e.what();
    }
    // The refused writer did not take the note over.
    EXPECT_NE(CampaignDirectoryLock::Holder(dir).find("first-campaign"), std::string::npos);
  }
  // Released with the writer: the next one gets the directory.
  EXPECT_EQ(CampaignDirectoryLock::Holder(dir), "");
  {
    CampaignDirectory third(dir, 1024.0, nullptr, LockHolder("third-campaign"));
    EXPECT_NE(CampaignDirectoryLock::Holder(dir).find("third-campaign"), std::string::npos);
  }
  fs::remove_all(dir);
}

TEST(CampaignDirectory, AFailedResultNeverOverwritesAResumableDirectory) {
  const std::string dir = rigloop::testing::TempDir("campaign_directory_failed");
  CampaignDirectory directory(dir, 1024.0, nullptr, LockHolder("failing"));
  CampaignResult failed;
  failed.outcome = CampaignOutcome::kFailed;
  failed.message = "stopped while waiting for the rig";
  // Nothing recorded yet: the failure is the only record, so it is written.
  EXPECT_TRUE(directory.WriteResult(failed));
  EXPECT_TRUE(fs::exists(dir + "/summary.json"));
  fs::remove(dir + "/summary.json");
  // An iteration on record (session_state.txt): the failure leaves the directory alone.
  io::WriteFileAtomically(dir + "/session_state.txt", "recorded\n");
  EXPECT_FALSE(ResultMayOverwrite(dir, CampaignOutcome::kFailed));
  EXPECT_FALSE(directory.WriteResult(failed));
  EXPECT_FALSE(fs::exists(dir + "/summary.json"));
  // A finished campaign writes its result.
  CampaignResult converged;
  converged.outcome = CampaignOutcome::kConverged;
  EXPECT_TRUE(ResultMayOverwrite(dir, CampaignOutcome::kConverged));
  EXPECT_TRUE(directory.WriteResult(converged));
  EXPECT_TRUE(fs::exists(dir + "/summary.json"));
  fs::remove_all(dir);
}

// Issue 12, finding 2: summary.json states the outcome by its name and the rolled-back
// iterations as fields (a flag per iteration and their count), not as words in a message.
TEST(CampaignDirectory, TheSummaryStatesTheOutcomeAndTheRolledBackIterations) {
  CampaignResult result;
  result.outcome = CampaignOutcome::kRefused;
  result.message = "iteration 3: drive refused: velocity 0.62 m/s exceeds the limit 0.585 m/s";
  for (int k = 0; k < 3; ++k) {
    correction::IterationRecord record;
    record.index = k;
    record.rolled_back = k >= 1;
    result.iterations.push_back(record);
  }
  EXPECT_EQ(result.rollbacks(), 2);
  const std::string json = CampaignSummaryJson(result);
  EXPECT_NE(json.find("\"status\": \"refused\","), std::string::npos) << json;
  EXPECT_NE(json.find("\"converged\": false,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"rollbacks\": 2,"), std::string::npos) << json;
  std::size_t flags = 0;
  for (auto at = json.find("\"rolled_back\": true"); at != std::string::npos;
       at = json.find("\"rolled_back\": true", at + 1)) {
    ++flags;
  }
  EXPECT_EQ(flags, 2u) << json;
}

// Issue 15: the replay count to tolerance per campaign. Each iteration says which replay it
// was (the identification run is replay 1), and replays_to_tolerance is the first kept one
// within the tolerance, null when none was.
TEST(CampaignDirectory, TheSummaryStatesTheReplaysToTolerance) {
  CampaignResult result;
  result.outcome = CampaignOutcome::kConverged;
  for (int k = 0; k < 3; ++k) {
    correction::IterationRecord record;
    record.index = k;
    result.iterations.push_back(record);
    result.iteration_replays.push_back(k + 2);
  }
  result.replays = 4;
  result.replays_to_tolerance = 4;
  std::string json = CampaignSummaryJson(result);
  EXPECT_NE(json.find("\"replays_to_tolerance\": 4,"), std::string::npos) << json;
  for (const char* replay : {"\"replay\": 2\n", "\"replay\": 3\n", "\"replay\": 4\n"}) {
    EXPECT_NE(json.find(replay), std::string::npos) << replay << json;
  }
  result.outcome = CampaignOutcome::kMaxIterations;
  result.replays_to_tolerance = -1;
  json = CampaignSummaryJson(result);
  EXPECT_NE(json.find("\"replays_to_tolerance\": null,"), std::string::npos) << json;
}

}  // namespace
}  // namespace rigloop::services
