// The campaign status codec: phase, outcome and the rolled-back fields come back as they were
// sent, through CDR as the topic carries them, and a status with an enum value this build does
// not know is rejected, never read as some other outcome.
#include "services/messages/campaign_codec.hpp"

#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>

namespace rigloop::services {
namespace {

CampaignStatusRecord ThroughCdr(const CampaignStatusRecord& sent) {
  msg::CampaignStatusPubSub type;
  msg::CampaignStatus message = ToMessage(sent);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&message)());
  EXPECT_TRUE(type.serialize(&message, &payload));
  msg::CampaignStatus received;
  EXPECT_TRUE(type.deserialize(&payload, &received));
  return FromMessage(received);
}

TEST(CampaignCodec, StatusKeepsPhaseOutcomeAndRollbacks) {
  for (const CampaignPhase phase : {CampaignPhase::kPending, CampaignPhase::kExciting,
                                    CampaignPhase::kIdentifying, CampaignPhase::kIterating}) {
    for (const CampaignOutcome outcome :
         {CampaignOutcome::kConverged, CampaignOutcome::kStalled, CampaignOutcome::kMaxIterations,
          CampaignOutcome::kDiverged, CampaignOutcome::kRefused, CampaignOutcome::kFailed,
          CampaignOutcome::kStopped, CampaignOutcome::kAtFloor}) {
      CampaignStatusRecord sent;
      sent.rig_id = "rig-a";
      sent.campaign_id = "c1";
      sent.phase = phase;
      sent.finished = true;
      sent.outcome = outcome;
      sent.iteration = 4;
      sent.rolled_back = true;
      sent.rollbacks = 2;
      sent.replays = 6;
      sent.summary_json = "{}\n";
      const CampaignStatusRecord got = ThroughCdr(sent);
      EXPECT_EQ(got.phase, phase);
      EXPECT_TRUE(got.finished);
      EXPECT_EQ(got.outcome, outcome) << ToString(outcome);
      EXPECT_TRUE(got.rolled_back);
      EXPECT_EQ(got.rollbacks, 2u);
      EXPECT_EQ(got.replays, 6u);
      EXPECT_EQ(got.summary_json, "{}\n");
    }
  }
}

TEST(CampaignCodec, UnknownPhaseOrOutcomeIsRejected) {
  CampaignStatusRecord sent;
  sent.rig_id = "rig-a";
  msg::CampaignStatus outcome = ToMessage(sent);
  outcome.outcome(static_cast<msg::CampaignOutcome>(8));  // one past OUTCOME_AT_FLOOR
  EXPECT_THROW((void)FromMessage(outcome), MessageRejected);
  msg::CampaignStatus phase = ToMessage(sent);
  phase.phase(static_cast<msg::CampaignPhase>(4));
  EXPECT_THROW((void)FromMessage(phase), MessageRejected);
}

TEST(CampaignCodec, PhaseNamesReadBack) {
  for (const CampaignPhase phase : {CampaignPhase::kPending, CampaignPhase::kExciting,
                                    CampaignPhase::kIdentifying, CampaignPhase::kIterating}) {
    EXPECT_EQ(CampaignPhaseFromString(ToString(phase)), phase);
  }
  EXPECT_THROW((void)CampaignPhaseFromString("converged"), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::services
