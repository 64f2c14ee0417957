// The committed seeds of the session-state fuzzer (fuzz/corpus/session_state_fuzz/) are states
// of today's schemas: a seed of an older schema is still read (the readers take older files), so
// the fuzzer would start from an old format's paths and miss the fields added since (the seed
// was rigloop.correction_session/6 while the session wrote /7). Each seed is read by its reader
// and must carry the schema the serialiser writes now; regenerate them with
// `build-sanitize/fuzz/codec_seeds fuzz/corpus` (docs/fuzzing.md).
#include <string>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/multi_channel_session.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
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

}  // namespace
}  // namespace rigloop::testing
