// The campaign outcome: its names (summary.json's "status") read back to the same outcome, every
// finished correction session has one, and the exit codes tell the outcomes apart where the
// README's table says they differ.
#include "services/campaign/campaign_outcome.hpp"

#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

namespace rigloop::services {
namespace {

const CampaignOutcome kAll[] = {CampaignOutcome::kConverged,     CampaignOutcome::kStalled,
                                CampaignOutcome::kMaxIterations, CampaignOutcome::kDiverged,
                                CampaignOutcome::kRefused,       CampaignOutcome::kFailed,
                                CampaignOutcome::kStopped,       CampaignOutcome::kAtFloor};

TEST(CampaignOutcome, NamesReadBackToTheSameOutcome) {
  std::set<std::string> names;
  for (const CampaignOutcome outcome : kAll) {
    EXPECT_EQ(CampaignOutcomeFromString(ToString(outcome)), outcome) << ToString(outcome);
    names.insert(ToString(outcome));
  }
  EXPECT_EQ(names.size(), std::size(kAll));
  try {
    (void)CampaignOutcomeFromString("rolled back");
    FAIL() << "an unknown name was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'rolled back'"), std::string::npos) << e.what();
  }
}

TEST(CampaignOutcome, EveryEndOfASessionIsAnOutcomeOfTheSameName) {
  using correction::SessionStatus;
  for (const SessionStatus status :
       {SessionStatus::kConverged, SessionStatus::kStalled, SessionStatus::kMaxIterations,
        SessionStatus::kDiverged, SessionStatus::kRefused, SessionStatus::kAtFloor}) {
    EXPECT_EQ(ToString(OutcomeOf(status)), correction::ToString(status));
  }
  EXPECT_THROW((void)OutcomeOf(SessionStatus::kRunning), std::logic_error);
}

TEST(CampaignOutcome, ExitCodesAsTheReadmeStatesThem) {
  EXPECT_EQ(ExitCode(CampaignOutcome::kConverged), 0);
  EXPECT_EQ(ExitCode(CampaignOutcome::kAtFloor), 0);
  EXPECT_EQ(ExitCode(CampaignOutcome::kStalled), 0);
  EXPECT_EQ(ExitCode(CampaignOutcome::kMaxIterations), 0);
  EXPECT_EQ(ExitCode(CampaignOutcome::kDiverged), 3);
  EXPECT_EQ(ExitCode(CampaignOutcome::kRefused), 4);
  EXPECT_EQ(ExitCode(CampaignOutcome::kFailed), 1);
  EXPECT_EQ(ExitCode(CampaignOutcome::kStopped), 130);
}

}  // namespace
}  // namespace rigloop::services
