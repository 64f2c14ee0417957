// Liveliness and presence as the ports see them: a reader created after its writer, in a
// participant that already tracked that writer with an earlier reader (a corrector running its
// second campaign), must count the writer as present. Domain 76 belongs to this file.
#include <chrono>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using std::chrono::milliseconds;
using ResponseReader = dds::Reader<msg::Response, msg::ResponsePubSub>;

// Each test on its own domain (76, 79): ctest runs them in parallel, and a writer of one would be
// present to the other's reader.
dds::ParticipantOptions Loopback(const std::string& name, int domain) {
  dds::ParticipantOptions options;
  options.profile_file = rigloop::testing::SourcePath("config/dds/loopback.xml");
  options.domain_id = domain;
  options.name = name;
  return options;
}

TEST(DdsPresence, ASecondReaderInTheSameParticipantSeesTheWriter) {
  dds::Participant rig(Loopback("presence rig", 76));
  dds::Writer<msg::Response, msg::ResponsePubSub> responses(rig, dds::kResponseTopic.topic,
                                                            dds::kResponseTopic.writer_profile);
  dds::Participant corrector(Loopback("presence corrector", 76));
  for (int campaign = 0; campaign < 3; ++campaign) {
    auto reader = std::make_unique<ResponseReader>(corrector, dds::kResponseTopic.topic,
                                                   dds::kResponseTopic.reader_profile);
    ASSERT_TRUE(reader->WaitForMatch(milliseconds(20000))) << "campaign " << campaign;
    const bool present = dds::detail::PollUntil(
        [&] { return reader->present_writers() > 0; }, milliseconds(20000));
    EXPECT_TRUE(present) << "campaign " << campaign << ": matched " << reader->matched();
    // What Fast DDS 2.9 itself reports (the reason for present_writers): alive only for the
    // first reader. Recorded, not asserted, so a fixed Fast DDS does not fail the test.
    std::printf("campaign %d: matched %d, alive %d\n", campaign, reader->matched(),
                reader->alive_writers());
  }
}

// A writer whose process goes away stops being present for a second-campaign reader too.
TEST(DdsPresence, AWriterThatGoesAwayIsNoLongerPresent) {
  dds::Participant corrector(Loopback("presence corrector 2", 79));
  auto rig = std::make_unique<dds::Participant>(Loopback("presence rig 2", 79));
  auto responses = std::make_unique<dds::Writer<msg::Response, msg::ResponsePubSub>>(
      *rig, dds::kResponseTopic.topic, dds::kResponseTopic.writer_profile);
  auto first = std::make_unique<ResponseReader>(corrector, dds::kResponseTopic.topic,
                                                dds::kResponseTopic.reader_profile);
  ASSERT_TRUE(first->WaitForMatch(milliseconds(20000)));
  first.reset();
  ResponseReader second(corrector, dds::kResponseTopic.topic, dds::kResponseTopic.reader_profile);
  ASSERT_TRUE(dds::detail::PollUntil([&] { return second.present_writers() > 0; },
                                     milliseconds(20000)));
  responses.reset();
  rig.reset();
  EXPECT_TRUE(dds::detail::PollUntil([&] { return second.present_writers() == 0; },
                                     milliseconds(30000)));
}

}  // namespace
}  // namespace rigloop::services
