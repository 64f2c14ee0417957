// services::dds::CheckedType: a sample that the generated deserialize cannot decode is refused
// (false), never an exception out of the reader. The inputs are the ones fuzz/drive_codec_fuzz
// and fuzz/identification_codec_fuzz found (fuzz/corpus/<target>/finding-*; there byte 0 is the
// fuzz target's flags, the rest the payload as received).
#include "services/dds/checked_type.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <fastcdr/exceptions/BadParamException.h>
#include <gtest/gtest.h>

#include "idl/generated_drive.hpp"
#include "idl/generated_identification.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::dds {
namespace {

// The payload of a fuzz input file (without its flags byte).
eprosima::fastrtps::rtps::SerializedPayload_t Payload(const std::string& corpus_file) {
  std::ifstream in(testing::SourcePath("fuzz/corpus/" + corpus_file), std::ios::binary);
  const std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
  EXPECT_GT(bytes.size(), 1u) << corpus_file;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::memcpy(payload.data, bytes.data() + 1, bytes.size() - 1);
  payload.length = static_cast<std::uint32_t>(bytes.size() - 1);
  return payload;
}

// A serialised response (as a rig node sends it) whose status.rejected byte is 2, as in
// fuzz/corpus/drive_codec_fuzz/finding-bool-byte-2. Built from the current type, so a field added
// to the message does not move the byte: it sits just before the error string's length.
eprosima::fastrtps::rtps::SerializedPayload_t ResponseWithBooleanByte(std::uint8_t value) {
  ResponseRecord record;
  record.campaign_id = "c1";
  record.displacement_m = Eigen::VectorXd::LinSpaced(6, 0.0, 1.0);
  record.rejected = true;
  record.error = "stroke";
  msg::Response message = ToMessage(record);
  msg::ResponsePubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&message)());
  EXPECT_TRUE(type.serialize(&message, &payload));
  const std::string bytes(reinterpret_cast<const char*>(payload.data), payload.length);
  const std::string error_field("\x07\0\0\0stroke\0", 11);  // length 7, little-endian
  const auto at = bytes.rfind(error_field);
  EXPECT_NE(at, std::string::npos);
  // rejected, stroke_limit_hit, valve_saturated, one byte of padding, then the string.
  EXPECT_EQ(payload.data[at - 4], 1);
  payload.data[at - 4] = value;
  return payload;
}

TEST(CheckedType, ResponseWithBooleanByte2IsRefusedNotThrown) {
  auto payload = ResponseWithBooleanByte(2);
  msg::Response message;
  // What a reader got before: Fast CDR's exception escapes the generated deserialize.
  msg::ResponsePubSub generated;
  EXPECT_THROW(generated.deserialize(&payload, &message), eprosima::fastcdr::exception::BadParamException);
  CheckedType<msg::ResponsePubSub> checked;
  EXPECT_FALSE(checked.deserialize(&payload, &message));
}

TEST(CheckedType, ModelUpdateWithUnknownEncapsulationIsRefusedNotThrown) {
  auto payload = Payload("identification_codec_fuzz/finding-encapsulation");
  msg::ModelUpdate message;
  msg::ModelUpdatePubSub generated;
  EXPECT_THROW(generated.deserialize(&payload, &message), eprosima::fastcdr::exception::BadParamException);
  CheckedType<msg::ModelUpdatePubSub> checked;
  EXPECT_FALSE(checked.deserialize(&payload, &message));
}

TEST(CheckedType, ValidSampleStillDecodes) {
  auto payload = ResponseWithBooleanByte(1);
  msg::Response message;
  CheckedType<msg::ResponsePubSub> checked;
  ASSERT_TRUE(checked.deserialize(&payload, &message));
  const ResponseRecord record = FromMessage(message);
  EXPECT_TRUE(record.rejected);
  EXPECT_EQ(record.error, "stroke");
  EXPECT_EQ(record.displacement_m.size(), 6);
}

}  // namespace
}  // namespace rigloop::services::dds
