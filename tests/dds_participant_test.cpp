// The DDS layer over the real Fast DDS on the loopback profile: refusing bad profiles, and a
// 1,000,000-sample drive crossing from this process to a `rigloop dds echo` child and back,
// whole and checksum-verified. Domain ids 40-49 belong to this file.
#include <signal.h>

#include <filesystem>
#include <fstream>

#include <string>

#include <gtest/gtest.h>

#include "services/dds/endpoint.hpp"
#include "services/dds/topics.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using DriveWriter = dds::Writer<msg::DriveFile, msg::DriveFilePubSub>;
using DriveReader = dds::Reader<msg::DriveFile, msg::DriveFilePubSub>;
using ResponseReader = dds::Reader<msg::Response, msg::ResponsePubSub>;
using std::chrono::milliseconds;
using std::chrono::seconds;

dds::ParticipantOptions Loopback(int domain) {
  dds::ParticipantOptions options;
  options.profile_file = rigloop::testing::SourcePath("config/dds/loopback.xml");
  options.domain_id = domain;
  return options;
}

TEST(DdsParticipant, MissingProfileFileRefusesToStart) {
  dds::ParticipantOptions options = Loopback(40);
  options.profile_file = "/nonexistent/profile.xml";
  EXPECT_THROW(dds::Participant{options}, std::invalid_argument);
}

TEST(DdsParticipant, MalformedProfileRefusesToStart) {
  const std::string dir = rigloop::testing::TempDir("dds_bad_profile");
  const std::string file = dir + "/broken.xml";
  std::ofstream(file) << "<dds><profiles><participant profile_name=";
  dds::ParticipantOptions options = Loopback(40);
  options.profile_file = file;
  EXPECT_THROW(dds::Participant{options}, std::runtime_error);
}

TEST(DdsParticipant, UnknownParticipantProfileRefusesToStart) {
  dds::ParticipantOptions options = Loopback(40);
  options.participant_profile = "no_such_profile";
  EXPECT_THROW(dds::Participant{options}, std::runtime_error);
}

TEST(DdsParticipant, InvalidDomainIsACallerMistake) {
  dds::ParticipantOptions options = Loopback(400);
  EXPECT_THROW(dds::Participant{options}, std::invalid_argument);
}

TEST(DdsParticipant, TakeTimesOutWhenNothingArrives) {
  dds::Participant participant(Loopback(41));
  DriveReader reader(participant, dds::kDriveTopic.topic, dds::kDriveTopic.reader_profile);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(reader.Take(milliseconds(200)).has_value());
  EXPECT_GE(std::chrono::steady_clock::now() - start, milliseconds(190));
}

class DdsEcho : public ::testing::Test {
 protected:
  // One domain per test: ctest runs the cases of this fixture in parallel, and a client on a
  // shared domain answered by the other case's echo ended before its own echo had started (its
  // SIGTERM then arrived before the handler: exit by signal; seen once in a CI run).
  const int domain_ =
      std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())
                  .find("Tampered") != std::string::npos
          ? 47
          : 42;

  void SetUp() override {
    echo_ = std::make_unique<rigloop::testing::ChildProcess>(
        std::vector<std::string>{rigloop::testing::RigloopExecutable(), "dds", "echo",
                                 "--dds-profile",
                                 rigloop::testing::SourcePath("config/dds/loopback.xml"),
                                 "--dds-domain", std::to_string(domain_), "--rig-id", "echo-test",
                                 "--count", "0", "--timeout", "90"},
        "dds_echo");
    participant_ = std::make_unique<dds::Participant>(Loopback(domain_));
    drives_ = std::make_unique<DriveWriter>(*participant_, dds::kDriveTopic.topic,
                                            dds::kDriveTopic.writer_profile);
    responses_ = std::make_unique<ResponseReader>(*participant_, dds::kResponseTopic.topic,
                                                  dds::kResponseTopic.reader_profile);
    ASSERT_TRUE(drives_->WaitForMatch(milliseconds(20000))) << echo_->Stderr();
    ASSERT_TRUE(responses_->WaitForMatch(milliseconds(20000))) << echo_->Stderr();
  }

  void TearDown() override {
    responses_.reset();
    drives_.reset();
    participant_.reset();
    echo_->Signal(SIGTERM);
    EXPECT_EQ(echo_->Wait(milliseconds(10000)), 0) << echo_->Stderr();
  }

  // The next response to `campaign`, skipping others; fails the test on timeout.
  ResponseRecord AwaitResponse(const std::string& campaign) {
    const auto deadline = std::chrono::steady_clock::now() + seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      auto message = responses_->Take(milliseconds(500));
      if (message && message->campaign_id() == campaign) return FromMessage(*message);
    }
    ADD_FAILURE() << "no response for " << campaign << "; echo stderr: " << echo_->Stderr();
    return {};
  }

  std::unique_ptr<rigloop::testing::ChildProcess> echo_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<DriveWriter> drives_;
  std::unique_ptr<ResponseReader> responses_;
};

TEST_F(DdsEcho, MillionSampleDriveCrossesProcessesWholeAndVerified) {
  DriveRecord drive;
  drive.rig_id = "echo-test";
  drive.campaign_id = "million";
  drive.iteration = 1;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Eigen::VectorXd::LinSpaced(1000000, -0.1, 0.1);
  drives_->Write(ToMessage(drive));
  const ResponseRecord response = AwaitResponse("million");
  EXPECT_FALSE(response.rejected) << response.error;
  EXPECT_EQ(response.drive_checksum, DriveChecksum(drive.drive_m));
  ASSERT_EQ(response.displacement_m.size(), 1000000);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.displacement_m, drive.drive_m, 0.0));
}

TEST_F(DdsEcho, TamperedDriveIsRejectedByTheReceiver) {
  DriveRecord drive;
  drive.rig_id = "echo-test";
  drive.campaign_id = "tampered";
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Eigen::VectorXd::Constant(4096, 0.01);
  msg::DriveFile message = ToMessage(drive);
  message.samples()[100] = 0.02;  // the checksum no longer matches
  drives_->Write(message);
  const ResponseRecord response = AwaitResponse("tampered");
  EXPECT_TRUE(response.rejected);
  EXPECT_NE(response.error.find("checksum"), std::string::npos) << response.error;
  EXPECT_EQ(response.displacement_m.size(), 0);
}

}  // namespace
}  // namespace rigloop::services
