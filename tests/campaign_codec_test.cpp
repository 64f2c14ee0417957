// The campaign status codec: phase, outcome and the rolled-back fields come back as they were
// sent, through CDR as the topic carries them, and a status with an enum value this build does
// not know is rejected, never read as some other outcome. The multi-channel request and status
// (settings schema, named reference channels, per-channel e_rel) come back too; an unknown
// schema or channels that do not make one block each are rejected; an older peer's layout
// (before those fields were appended) is read as a single-channel request or status, and a
// newer sample starts with exactly the bytes an older peer reads.
#include "services/messages/campaign_codec.hpp"

#include <cstring>
#include <vector>

#include "services/dds/checked_type.hpp"
#include "tests/support/older_payload.hpp"

#include <fastcdr/Cdr.h>
#include <fastdds/rtps/common/SerializedPayload.h>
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

template <class PubSub, class Message>
Message ThroughCheckedType(const Message& sent, eprosima::fastrtps::rtps::SerializedPayload_t* out) {
  dds::CheckedType<PubSub> type;
  Message copy = sent;
  out->reserve(type.getSerializedSizeProvider(&copy)());
  EXPECT_TRUE(type.serialize(&copy, out));
  Message received;
  EXPECT_TRUE(type.deserialize(out, &received));
  return received;
}

CampaignRequestRecord MultiChannelRequest() {
  CampaignRequestRecord sent;
  sent.rig_id = "two-post";
  sent.campaign_id = "c2";
  sent.sample_rate_hz = 1024.0;
  sent.config_yaml = "orders: [8]\n";
  sent.output_dir = "/tmp/x";
  sent.settings_schema = kMultiChannelSettingsSchema;
  sent.reference_channels = {"front.displacement", "body.acceleration"};
  sent.reference_units = {"m", "m/s^2"};
  sent.reference.resize(3, 2);
  sent.reference << 0.001, -2.5, 0.002, 0.125, -0.003, 1e-300;
  return sent;
}

TEST(CampaignCodec, AMultiChannelRequestKeepsItsNamedChannels) {
  const CampaignRequestRecord sent = MultiChannelRequest();
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  const CampaignRequestRecord got =
      FromMessage(ThroughCheckedType<msg::CampaignRequestPubSub>(ToMessage(sent), &payload));
  EXPECT_TRUE(got.multi_channel());
  EXPECT_EQ(got.reference_channels, sent.reference_channels);
  EXPECT_EQ(got.reference_units, sent.reference_units);
  ASSERT_EQ(got.reference.rows(), 3);
  ASSERT_EQ(got.reference.cols(), 2);
  // Doubles travel as their bits: compared bit for bit, not within a tolerance.
  EXPECT_EQ(std::memcmp(got.reference.data(), sent.reference.data(), 6 * sizeof(double)), 0);
  EXPECT_EQ(got.reference_m.size(), 0);
}

TEST(CampaignCodec, AnUnknownSchemaOrChannelsWithoutBlocksAreRejected) {
  msg::CampaignRequest schema = ToMessage(MultiChannelRequest());
  schema.settings_schema("rigloop.multi_channel_settings/2");
  EXPECT_THROW((void)FromMessage(schema), MessageRejected);
  msg::CampaignRequest units = ToMessage(MultiChannelRequest());
  units.reference_units({"m"});
  EXPECT_THROW((void)FromMessage(units), MessageRejected);
  CampaignRequestRecord odd = MultiChannelRequest();
  odd.reference_channels.push_back("rear.displacement");
  odd.reference_units.push_back("m");
  odd.reference = Eigen::MatrixXd::Zero(7, 1);  // 7 samples are not 3 equal blocks
  EXPECT_THROW((void)FromMessage(ToMessage(odd)), MessageRejected);
  CampaignRequestRecord single;
  single.reference_m = Eigen::VectorXd::Zero(4);
  msg::CampaignRequest named = ToMessage(single);
  named.reference_channels({"drive"});
  EXPECT_THROW((void)FromMessage(named), MessageRejected);

  CampaignStatusRecord status;
  status.channels = {"a", "b"};
  status.channel_rel_rms_error_percent = {1.0};
  EXPECT_THROW((void)FromMessage(ToMessage(status)), MessageRejected);
}

using rigloop::testing::OlderPayload;

// The fields of CampaignRequest before the append, as an older peer writes them.
void WriteOlderRequest(const msg::CampaignRequest& m, eprosima::fastcdr::Cdr& cdr) {
  cdr << m.rig_id() << m.campaign_id() << m.sample_rate_hz() << m.samples() << m.reference()
      << m.checksum() << m.config_yaml() << m.output_dir() << m.resume() << m.model_json();
}

// The fields of CampaignStatus before the channels, as the oldest peer writes them.
void WriteOlderStatus(const msg::CampaignStatus& m, eprosima::fastcdr::Cdr& cdr) {
  cdr << m.rig_id() << m.campaign_id() << static_cast<std::uint32_t>(m.phase()) << m.finished()
      << static_cast<std::uint32_t>(m.outcome()) << m.iteration() << m.rel_rms_error_percent()
      << m.peak_error() << m.drive_peak() << m.clipped() << m.rolled_back() << m.rollbacks()
      << m.replays() << m.model_spec() << m.message() << m.summary_json();
}

TEST(CampaignCodec, AnOlderPeersRequestIsReadAsSingleChannelAndANewerOneStartsWithIt) {
  CampaignRequestRecord sent;
  sent.rig_id = "msp25";
  sent.campaign_id = "old-1";
  sent.sample_rate_hz = 1024.0;
  sent.reference_m = Eigen::VectorXd::LinSpaced(5, 0.0, 0.004);
  sent.config_yaml = "correction:\n  max_iterations: 3\n";
  sent.output_dir = "/tmp/old";
  sent.resume = true;
  sent.model_json = "{}";
  const msg::CampaignRequest message = ToMessage(sent);
  eprosima::fastrtps::rtps::SerializedPayload_t older;
  OlderPayload([&](eprosima::fastcdr::Cdr& cdr) { WriteOlderRequest(message, cdr); }, &older);

  dds::CheckedType<msg::CampaignRequestPubSub> type;
  msg::CampaignRequest received;
  ASSERT_TRUE(type.deserialize(&older, &received));
  const CampaignRequestRecord got = FromMessage(received);
  EXPECT_FALSE(got.multi_channel());
  EXPECT_EQ(got.rig_id, "msp25");
  EXPECT_EQ(got.campaign_id, "old-1");
  ASSERT_EQ(got.reference_m.size(), 5);
  EXPECT_EQ(std::memcmp(got.reference_m.data(), sent.reference_m.data(), 5 * sizeof(double)), 0);
  EXPECT_EQ(got.config_yaml, sent.config_yaml);
  EXPECT_EQ(got.output_dir, sent.output_dir);
  EXPECT_TRUE(got.resume);
  EXPECT_EQ(got.model_json, "{}");
  // Cut inside an older field, it is no layout at all: dropped.
  older.length -= 1;
  EXPECT_FALSE(type.deserialize(&older, &received));
  older.length += 1;

  // A newer sample (multi-channel even), read as an older peer reads it (the fields it knows, in
  // order, then it stops), gives those fields as sent; the appended ones follow them.
  const msg::CampaignRequest newer = ToMessage(MultiChannelRequest());
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  (void)ThroughCheckedType<msg::CampaignRequestPubSub>(newer, &payload);
  eprosima::fastcdr::FastBuffer newer_buffer(reinterpret_cast<char*>(payload.data), payload.length);
  eprosima::fastcdr::Cdr in(newer_buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                            eprosima::fastcdr::Cdr::DDS_CDR);
  in.read_encapsulation();
  std::string rig_id, campaign_id, config_yaml, output_dir, model_json;
  double rate = 0.0;
  std::uint64_t samples = 0, checksum = 0;
  std::vector<double> reference;
  bool resume = true;
  in >> rig_id >> campaign_id >> rate >> samples >> reference >> checksum >> config_yaml >>
      output_dir >> resume >> model_json;
  EXPECT_EQ(rig_id, newer.rig_id());
  EXPECT_EQ(campaign_id, newer.campaign_id());
  EXPECT_EQ(rate, newer.sample_rate_hz());
  EXPECT_EQ(samples, 6u);
  ASSERT_EQ(reference.size(), 6u);
  EXPECT_EQ(std::memcmp(reference.data(), newer.reference().data(), 6 * sizeof(double)), 0);
  EXPECT_EQ(checksum, newer.checksum());
  EXPECT_EQ(config_yaml, newer.config_yaml());
  EXPECT_EQ(output_dir, newer.output_dir());
  EXPECT_FALSE(resume);
  EXPECT_EQ(model_json, "");
  EXPECT_GT(payload.length, in.getSerializedDataLength() + 3);
}

TEST(CampaignCodec, AnOlderPeersStatusIsReadAsSingleChannel) {
  CampaignStatusRecord sent;
  sent.rig_id = "msp25";
  sent.campaign_id = "old-2";
  sent.phase = CampaignPhase::kIterating;
  sent.finished = true;
  sent.outcome = CampaignOutcome::kConverged;
  sent.iteration = 3;
  sent.rel_rms_error_percent = 0.25;
  sent.replays = 5;
  sent.summary_json = "{}\n";
  const msg::CampaignStatus m = ToMessage(sent);
  eprosima::fastrtps::rtps::SerializedPayload_t older;
  OlderPayload(
      [&m](eprosima::fastcdr::Cdr& cdr) { WriteOlderStatus(m, cdr); },
      &older);
  dds::CheckedType<msg::CampaignStatusPubSub> type;
  msg::CampaignStatus received;
  ASSERT_TRUE(type.deserialize(&older, &received));
  const CampaignStatusRecord got = FromMessage(received);
  EXPECT_EQ(got.outcome, CampaignOutcome::kConverged);
  EXPECT_EQ(got.iteration, 3u);
  EXPECT_EQ(got.rel_rms_error_percent, 0.25);
  EXPECT_EQ(got.replays, 5u);
  EXPECT_EQ(got.summary_json, "{}\n");
  EXPECT_TRUE(got.channels.empty());
}

// input_refused (appended after the channels): a corrector's refusal of the request's input
// comes back as sent; the multi-channel layout written before it (a peer of the previous
// build) is still read, with its channels and input_refused false (a failure, as that peer
// meant); set on anything but a failed campaign's end it is rejected.
TEST(CampaignCodec, ARefusalOfInputIsCarriedAndTheLayoutBeforeItIsStillRead) {
  CampaignStatusRecord sent;
  sent.rig_id = "two-post";
  sent.campaign_id = "refused-1";
  sent.finished = true;
  sent.outcome = CampaignOutcome::kFailed;
  sent.message = "reference.csv: the reference exceeds the stroke";
  sent.input_refused = true;
  const CampaignStatusRecord got = ThroughCdr(sent);
  EXPECT_TRUE(got.input_refused);
  EXPECT_EQ(got.message, sent.message);
  sent.outcome = CampaignOutcome::kStopped;
  EXPECT_THROW((void)FromMessage(ToMessage(sent)), MessageRejected);

  CampaignStatusRecord multi;
  multi.rig_id = "two-post";
  multi.campaign_id = "mc-old";
  multi.phase = CampaignPhase::kIterating;
  multi.iteration = 2;
  multi.channels = {"front.displacement", "rear.displacement"};
  multi.channel_rel_rms_error_percent = {0.5, 0.25};
  const msg::CampaignStatus m = ToMessage(multi);
  eprosima::fastrtps::rtps::SerializedPayload_t older;
  OlderPayload(
      [&m](eprosima::fastcdr::Cdr& cdr) {
        WriteOlderStatus(m, cdr);
        cdr << m.channels() << m.channel_rel_rms_error_percent();
      },
      &older);
  dds::CheckedType<msg::CampaignStatusPubSub> type;
  msg::CampaignStatus received;
  ASSERT_TRUE(type.deserialize(&older, &received));
  const CampaignStatusRecord read = FromMessage(received);
  EXPECT_EQ(read.iteration, 2u);
  EXPECT_EQ(read.channels, multi.channels);
  EXPECT_EQ(read.channel_rel_rms_error_percent, multi.channel_rel_rms_error_percent);
  EXPECT_FALSE(read.input_refused);
  // Cut inside the channels, it is no layout at all: dropped.
  older.length -= 5;
  EXPECT_FALSE(type.deserialize(&older, &received));
}

}  // namespace
}  // namespace rigloop::services
