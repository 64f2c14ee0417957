// The committed seeds of the session-state fuzzer (fuzz/corpus/session_state_fuzz/) are states
// of today's schemas: a seed of an older schema is still read (the readers take older files), so
// the fuzzer would start from an old format's paths and miss the fields added since (the seed
// was rigloop.correction_session/6 while the session wrote /7). Each seed is read by its reader
// and must carry the schema the serialiser writes now; regenerate them with
// `build-sanitize/fuzz/codec_seeds fuzz/corpus` (docs/fuzzing.md).
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/multi_channel_session.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/dds/checked_type.hpp"
#include "services/messages/campaign_codec.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {
namespace {

std::string FirstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

TEST(FuzzSeeds, SessionStateSeedsAreTodaysSchemas) {
  const std::string dir = SourcePath("fuzz/corpus/session_state_fuzz/");
  const std::string single = ReadText(dir + "state");
  ASSERT_FALSE(single.empty()) << dir << "state";
  EXPECT_EQ(FirstLine(single), FirstLine(correction::SerializeSessionState({})));
  // Read whole by today's reader, and written back the same: every field is one it knows.
  EXPECT_EQ(correction::SerializeSessionState(correction::DeserializeSessionState(single)), single);

  const std::string multi = ReadText(dir + "multi_channel_state");
  ASSERT_FALSE(multi.empty()) << dir << "multi_channel_state";
  EXPECT_EQ(FirstLine(multi), FirstLine(correction::SerializeMultiChannelState({})));
  EXPECT_EQ(correction::SerializeMultiChannelState(correction::DeserializeMultiChannelState(multi)),
            multi);
}

// The multi-channel model seeds (fuzz/corpus/multi_channel_model_fuzz/) are read by today's
// reader and written back the same: the schema the campaign writes and no field it lacks.
TEST(FuzzSeeds, MultiChannelModelSeedsAreTodaysSchema) {
  const std::string dir = SourcePath("fuzz/corpus/multi_channel_model_fuzz/");
  for (const char* name : {"model_ss", "model_frf"}) {
    const std::string text = ReadText(dir + name);
    ASSERT_FALSE(text.empty()) << dir << name;
    EXPECT_NE(text.find(std::string("\"") + services::kMultiChannelModelSchema + "\""),
              std::string::npos)
        << name;
    EXPECT_EQ(services::MultiChannelModelJson(services::ParseMultiChannelModel(text, name)), text)
        << name;
  }
}

// Whether `bytes` (a seed's payload) decodes as `Message` with fastddsgen's reader of today's
// layout (`today`) and with the type support the topics register (CheckedType: today's or an
// older peer's layout), then FromMessage.
template <class PubSub>
void Decode(const std::string& bytes, bool* today, bool* checked) {
  // Filled in place: SerializedPayload_t copies its data pointer, not the bytes, so a payload
  // returned by value without copy elision was freed twice (ASan: double-free, build-sanitize).
  const auto fill = [&](eprosima::fastrtps::rtps::SerializedPayload_t* payload) {
    payload->reserve(static_cast<std::uint32_t>(bytes.size()));
    std::memcpy(payload->data, bytes.data(), bytes.size());
    payload->length = static_cast<std::uint32_t>(bytes.size());
  };
  typename PubSub::type message;
  eprosima::fastrtps::rtps::SerializedPayload_t a;
  fill(&a);
  PubSub plain;
  try {
    *today = plain.deserialize(&a, &message);
  } catch (const std::exception&) {
    *today = false;
  }
  eprosima::fastrtps::rtps::SerializedPayload_t b;
  fill(&b);
  services::dds::CheckedType<PubSub> type;
  *checked = type.deserialize(&b, &message);
  if (*checked) (void)services::FromMessage(message);  // throws if it is not a valid message
}

// The codec seeds (fuzz/corpus/{campaign,drive}_codec_fuzz/) are valid messages of today's
// layouts, and those named *_before_* of an older peer's layout, which only the older-layout
// readers take (services/messages/older_layout.hpp): the campaign seeds were still the layouts
// from before the multi-channel fields, under today's names, so the fuzzer never started from a
// multi-channel request or status.
TEST(FuzzSeeds, CodecSeedsAreTodaysLayoutsOrNamedOlder) {
  int older = 0, today_seen = 0;
  for (const char* target : {"campaign_codec_fuzz", "drive_codec_fuzz"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(SourcePath(std::string("fuzz/corpus/") + target))) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("finding-", 0) == 0) continue;  // a fuzzer's finding, malformed on purpose
      const std::string seed = ReadText(entry.path().string());
      ASSERT_GT(seed.size(), 1u) << name;
      const unsigned type = static_cast<unsigned char>(seed[0]) & 0x0f;
      const std::string payload = seed.substr(1);
      bool today = false, checked = false;
      if (std::string(target) == "campaign_codec_fuzz") {
        if (type == 0) Decode<msg::CampaignRequestPubSub>(payload, &today, &checked);
        if (type == 1) Decode<msg::CampaignStatusPubSub>(payload, &today, &checked);
      } else {
        if (type == 0) Decode<msg::DriveFilePubSub>(payload, &today, &checked);
        if (type == 1) Decode<msg::ResponsePubSub>(payload, &today, &checked);
        if (type == 2) Decode<msg::RigInfoPubSub>(payload, &today, &checked);
      }
      EXPECT_TRUE(checked) << target << "/" << name << " does not decode";
      const bool named_older = name.find("_before_") != std::string::npos;
      EXPECT_EQ(today, !named_older)
          << target << "/" << name
          << (today ? " is today's layout but named older" : " is an older layout: name it so");
      (named_older ? older : today_seen) += 1;
    }
  }
  // Older: 3 campaign messages before the channels, the request before rig_yaml, the status
  // before input_refused, the rig info before the channels, before the noise, before the
  // config digest and before the config values. Today's: 6 campaign messages, 7 drives,
  // responses and rig infos.
  EXPECT_EQ(older, 9);
  EXPECT_EQ(today_seen, 13);
}

}  // namespace
}  // namespace rigloop::testing
