// The drive/response codecs: what goes out comes back whole, and a sample whose length or
// checksum does not match is rejected, never used. An older rig node's RigInfo (the layouts
// before the channels and before the noise) is read, not dropped.
#include "services/messages/drive_codec.hpp"

#include <fastcdr/Cdr.h>
#include <gtest/gtest.h>

#include "services/dds/checked_type.hpp"
#include "tests/support/older_payload.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::services {
namespace {

DriveRecord MakeDrive(Eigen::Index n) {
  DriveRecord drive;
  drive.rig_id = "rig-a";
  drive.campaign_id = "c1";
  drive.iteration = 3;
  drive.kind = DriveKind::kIdentification;
  drive.noise_stream = 42;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Eigen::VectorXd::LinSpaced(n, -0.01, 0.02);
  return drive;
}

TEST(DriveCodec, DriveRoundTripKeepsEverything) {
  const DriveRecord sent = MakeDrive(1000);
  const DriveRecord got = FromMessage(ToMessage(sent));
  EXPECT_EQ(got.rig_id, "rig-a");
  EXPECT_EQ(got.campaign_id, "c1");
  EXPECT_EQ(got.iteration, 3u);
  EXPECT_EQ(got.kind, DriveKind::kIdentification);
  EXPECT_EQ(got.noise_stream, 42u);
  EXPECT_DOUBLE_EQ(got.sample_rate_hz, 1024.0);
  EXPECT_TRUE(testing::AllNearAbs(got.drive_m, sent.drive_m, 0.0));
}

TEST(DriveCodec, TruncatedDriveIsRejected) {
  msg::DriveFile message = ToMessage(MakeDrive(1000));
  message.samples().pop_back();
  EXPECT_THROW(FromMessage(message), MessageRejected);
}

TEST(DriveCodec, WrongSampleCountIsRejected) {
  msg::DriveFile message = ToMessage(MakeDrive(1000));
  message.samples_per_channel(999);
  EXPECT_THROW(FromMessage(message), MessageRejected);
}

TEST(DriveCodec, CorruptedSampleIsRejected) {
  msg::DriveFile message = ToMessage(MakeDrive(1000));
  message.samples()[500] += 1e-12;
  try {
    FromMessage(message);
    FAIL() << "a corrupted drive was accepted";
  } catch (const MessageRejected& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST(DriveCodec, ResponseRoundTripWithForce) {
  ResponseRecord sent;
  sent.rig_id = "rig-a";
  sent.campaign_id = "c1";
  sent.iteration = 2;
  sent.sample_rate_hz = 1024.0;
  sent.drive_checksum = 7;
  sent.displacement_m = Eigen::VectorXd::LinSpaced(64, 0.0, 1.0);
  sent.force_n = Eigen::VectorXd::LinSpaced(64, -5.0, 5.0);
  sent.stroke_limit_hit = true;
  const ResponseRecord got = FromMessage(ToMessage(sent));
  EXPECT_TRUE(testing::AllNearAbs(got.displacement_m, sent.displacement_m, 0.0));
  EXPECT_TRUE(testing::AllNearAbs(got.force_n, sent.force_n, 0.0));
  EXPECT_TRUE(got.stroke_limit_hit);
  EXPECT_FALSE(got.valve_saturated);
  EXPECT_EQ(got.drive_checksum, 7u);
}

TEST(DriveCodec, ResponseWithSwappedChannelsFailsChecksum) {
  ResponseRecord sent;
  sent.campaign_id = "c1";
  sent.displacement_m = Eigen::VectorXd::Constant(8, 1.0);
  sent.force_n = Eigen::VectorXd::Constant(8, 2.0);
  msg::Response message = ToMessage(sent);
  std::swap(message.samples()[0], message.samples()[8]);
  EXPECT_THROW(FromMessage(message), MessageRejected);
}

// A sample count whose product with the channel count wraps around to the real length (found
// by review while writing fuzz/drive_codec_fuzz.cpp): rejected, not a vector of 2^63 samples.
TEST(DriveCodec, ResponseWithWrappingSampleCountIsRejected) {
  ResponseRecord sent;
  sent.campaign_id = "c1";
  sent.displacement_m = Eigen::VectorXd::Constant(1, 1.0);
  sent.force_n = Eigen::VectorXd::Constant(1, 2.0);
  msg::Response message = ToMessage(sent);
  ASSERT_EQ(message.samples().size(), 2u);
  message.samples_per_channel((std::uint64_t{1} << 63) + 1);  // 2 * (2^63 + 1) == 2 mod 2^64
  try {
    FromMessage(message);
    FAIL() << "accepted";
  } catch (const MessageRejected& e) {
    EXPECT_NE(std::string(e.what()).find("length mismatch"), std::string::npos) << e.what();
  }
}

TEST(DriveCodec, DriveKindNames) {
  for (DriveKind kind :
       {DriveKind::kIdentification, DriveKind::kCorrection, DriveKind::kVerification}) {
    EXPECT_EQ(DriveKindFromString(ToString(kind)), kind);
  }
  EXPECT_THROW(DriveKindFromString("replay"), std::invalid_argument);
}

// A multi-channel rig's records (issue 16): named channels in, named channels out, the rig's
// channels with their limits in RigInfo; the checksum is over the channel-major samples.
TEST(DriveCodec, MultiChannelRecordsRoundTrip) {
  DriveRecord drive = MakeDrive(0);
  drive.channel_names = {"front.drive", "rear.drive"};
  drive.channels_m = Eigen::MatrixXd::Random(300, 2) * 0.01;
  const msg::DriveFile message = ToMessage(drive);
  EXPECT_EQ(message.samples_per_channel(), 300u);
  EXPECT_EQ(message.checksum(), DriveChecksum(drive));
  EXPECT_EQ(message.samples()[300], drive.channels_m(0, 1));  // channel-major
  const DriveRecord got = FromMessage(message);
  EXPECT_TRUE(got.multi_channel());
  EXPECT_EQ(got.channel_names, drive.channel_names);
  EXPECT_EQ(got.drive_m.size(), 0);
  EXPECT_TRUE(testing::AllNearAbs(got.channels_m, drive.channels_m, 0.0));
  EXPECT_EQ(got.samples_per_channel(), 300);
  // The single-channel layout stays one: ["drive"].
  EXPECT_FALSE(FromMessage(ToMessage(MakeDrive(10))).multi_channel());
  msg::DriveFile twice = message;
  twice.channel_names({"front.drive", "front.drive"});
  EXPECT_THROW(FromMessage(twice), MessageRejected);

  ResponseRecord response = ResponseTo(drive);
  EXPECT_EQ(response.drive_checksum, DriveChecksum(drive));
  response.channel_names = {"front.displacement", "rear.displacement", "body.front.acceleration"};
  response.channels = Eigen::MatrixXd::Random(300, 3);
  const ResponseRecord back = FromMessage(ToMessage(response));
  EXPECT_EQ(back.channel_names, response.channel_names);
  EXPECT_TRUE(testing::AllNearAbs(back.channels, response.channels, 0.0));
  EXPECT_EQ(back.displacement_m.size(), 0);

  RigInfoRecord info;
  info.rig_id = "two-post";
  info.kind = "road-sim";
  info.sample_rate_hz = 1024.0;
  core::RigLimits rear;
  rear.stroke_m = 0.1;
  info.drive_channels = {{"front.drive", info.limits}, {"rear.drive", rear}};
  info.response_channels = {
      {"front.displacement", rig_sim::ChannelQuantity::kDisplacement, 1e-5},
      {"body.front.acceleration", rig_sim::ChannelQuantity::kAcceleration, 0.02}};
  info.config_digest = "fnv1a64:0123456789abcdef";
  info.config_values = "model: two_post_halfcar\nbody.sprung_mass_kg: 700\n";
  const RigInfoRecord announced = FromMessage(ToMessage(info));
  EXPECT_EQ(announced.config_digest, info.config_digest);
  EXPECT_EQ(announced.config_values, info.config_values);
  ASSERT_EQ(announced.drive_channels.size(), 2u);
  EXPECT_EQ(announced.drive_channels[1].name, "rear.drive");
  EXPECT_DOUBLE_EQ(announced.drive_channels[1].limits.stroke_m, 0.1);
  ASSERT_EQ(announced.response_channels.size(), 2u);
  EXPECT_EQ(announced.response_channels[1].quantity, rig_sim::ChannelQuantity::kAcceleration);
  EXPECT_DOUBLE_EQ(announced.response_channels[1].noise_rms, 0.02);
  // A channel's invalid limits, or an unknown quantity, are refused naming the channel.
  msg::RigInfo bad = ToMessage(info);
  bad.drive_channels()[1].velocity_m_s(-1.0);
  try {
    FromMessage(bad);
    FAIL() << "negative velocity limit accepted";
  } catch (const MessageRejected& e) {
    EXPECT_NE(std::string(e.what()).find("drive channel 'rear.drive'"), std::string::npos)
        << e.what();
  }
  bad = ToMessage(info);
  bad.response_channels()[0].quantity("jerk");
  EXPECT_THROW(FromMessage(bad), MessageRejected);
}

using rigloop::testing::OlderPayload;

// A rig node of the build before the road simulators writes RigInfo without drive_channels and
// response_channels; one of the build before the noise floor without measurement_noise_rms_m
// (inserted after force_n); a road simulator's node of the build before config_digest without
// it. fastddsgen's reader runs out of bytes (or misreads) on each and the sample was dropped: a
// newer campaign never saw such a node. Each is read now, the missing fields empty or 0; cut
// short, none is a layout.
TEST(DriveCodec, AnOlderRigNodesRigInfoIsRead) {
  const std::string node = "0123456789abcdef01234567";
  const auto common = [](eprosima::fastcdr::Cdr& cdr) {
    cdr << std::string("msp25") << std::string("msp25-sim") << 1024.0 << 0.125 << 2.0 << 0.0
        << 25000.0;
  };
  dds::CheckedType<msg::RigInfoPubSub> type;
  {
    eprosima::fastrtps::rtps::SerializedPayload_t payload;
    OlderPayload([&](eprosima::fastcdr::Cdr& cdr) {
      common(cdr);
      cdr << 2.28e-6 << node << std::uint64_t{1700000000000000000} << std::string("c-7");
    }, &payload);
    msg::RigInfo received;
    ASSERT_TRUE(type.deserialize(&payload, &received));
    const RigInfoRecord got = FromMessage(received);
    EXPECT_EQ(got.rig_id, "msp25");
    EXPECT_EQ(got.kind, "msp25-sim");
    EXPECT_EQ(got.sample_rate_hz, 1024.0);
    EXPECT_EQ(got.limits.stroke_m, 0.125);
    EXPECT_EQ(got.limits.force_n, 25000.0);
    EXPECT_EQ(got.measurement_noise_rms_m, 2.28e-6);
    EXPECT_EQ(got.node_id, node);
    EXPECT_EQ(got.announced_ns, 1700000000000000000u);
    EXPECT_EQ(got.serving_campaign_id, "c-7");
    EXPECT_FALSE(got.multi_channel());
    payload.length -= 4;  // cut inside serving_campaign_id
    EXPECT_FALSE(type.deserialize(&payload, &received));
  }
  {
    eprosima::fastrtps::rtps::SerializedPayload_t payload;
    OlderPayload([&](eprosima::fastcdr::Cdr& cdr) {
      common(cdr);
      cdr << node << std::uint64_t{1600000000000000000} << std::string("");
    }, &payload);
    msg::RigInfo received;
    ASSERT_TRUE(type.deserialize(&payload, &received));
    const RigInfoRecord got = FromMessage(received);
    EXPECT_EQ(got.node_id, node);
    EXPECT_EQ(got.announced_ns, 1600000000000000000u);
    EXPECT_EQ(got.serving_campaign_id, "");
    EXPECT_EQ(got.measurement_noise_rms_m, 0.0);  // not known
    EXPECT_EQ(got.limits.velocity_m_s, 2.0);
  }
  {
    // A road simulator's node of the build before config_digest: its channels are read, the
    // digest is empty (not announced).
    RigInfoRecord info;
    info.rig_id = "two-post";
    info.kind = "road-sim";
    info.sample_rate_hz = 1024.0;
    info.node_id = node;
    info.drive_channels = {{"front.drive", info.limits}, {"rear.drive", info.limits}};
    info.response_channels = {
        {"front.displacement", rig_sim::ChannelQuantity::kDisplacement, 1e-5}};
    const msg::RigInfo m = ToMessage(info);
    eprosima::fastrtps::rtps::SerializedPayload_t payload;
    OlderPayload([&](eprosima::fastcdr::Cdr& cdr) {
      cdr << m.rig_id() << m.kind() << m.sample_rate_hz() << m.stroke_m() << m.velocity_m_s()
          << m.acceleration_m_s2() << m.force_n() << m.measurement_noise_rms_m() << m.node_id()
          << m.announced_ns() << m.serving_campaign_id() << m.drive_channels()
          << m.response_channels();
    }, &payload);
    msg::RigInfo received;
    ASSERT_TRUE(type.deserialize(&payload, &received));
    const RigInfoRecord got = FromMessage(received);
    EXPECT_EQ(got.kind, "road-sim");
    ASSERT_EQ(got.drive_channels.size(), 2u);
    EXPECT_EQ(got.drive_channels[1].name, "rear.drive");
    ASSERT_EQ(got.response_channels.size(), 1u);
    EXPECT_EQ(got.config_digest, "");
    payload.length -= 8;  // cut inside the response channels
    EXPECT_FALSE(type.deserialize(&payload, &received));
    // A road simulator's node of the build before config_values: the digest is read, the
    // values are empty (not announced: a mismatch is named by digest only).
    eprosima::fastrtps::rtps::SerializedPayload_t with_digest;
    OlderPayload([&](eprosima::fastcdr::Cdr& cdr) {
      cdr << m.rig_id() << m.kind() << m.sample_rate_hz() << m.stroke_m() << m.velocity_m_s()
          << m.acceleration_m_s2() << m.force_n() << m.measurement_noise_rms_m() << m.node_id()
          << m.announced_ns() << m.serving_campaign_id() << m.drive_channels()
          << m.response_channels() << std::string("fnv1a64:0123456789abcdef");
    }, &with_digest);
    ASSERT_TRUE(type.deserialize(&with_digest, &received));
    const RigInfoRecord digested = FromMessage(received);
    EXPECT_EQ(digested.config_digest, "fnv1a64:0123456789abcdef");
    EXPECT_EQ(digested.config_values, "");
    ASSERT_EQ(digested.drive_channels.size(), 2u);
  }
  {
    // The first layout (no node id, no claim) is not read: such a node keeps no claim.
    eprosima::fastrtps::rtps::SerializedPayload_t payload;
    OlderPayload([&](eprosima::fastcdr::Cdr& cdr) { common(cdr); }, &payload);
    msg::RigInfo received;
    EXPECT_FALSE(type.deserialize(&payload, &received));
  }
}

}  // namespace
}  // namespace rigloop::services
