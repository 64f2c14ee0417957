// FileExchangeRig (the bridge's rig) against the StandinController in this process, no DDS:
// a drive is answered with the simulator's response (the ticket carries the noise stream); a
// drive beyond the limits never reaches the outbox; no response within the timeout, a bad
// response file and a controller's refusal each come back rejected, naming the file; and a
// bridge that restarts finds its pending drive in the outbox and never writes it twice.
#include "services/bridge/file_exchange_rig.hpp"

#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <thread>

#include <gtest/gtest.h>

#include "rig_sim/msp25_rig.hpp"
#include "services/bridge/standin_controller.hpp"
#include "services/config/rig_config.hpp"
#include "services/logging.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::bridge {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using std::chrono::seconds;

rig_sim::Msp25Config Rig() {
  return LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
}

RigInfoRecord Info(const rig_sim::Msp25Config& config) {
  RigInfoRecord info;
  info.rig_id = config.rig_id;
  info.kind = "file-exchange-bridge";
  info.sample_rate_hz = config.rates.output_hz;
  info.limits = config.limits;
  return info;
}

DriveRecord Drive(const std::string& rig_id, std::uint32_t iteration, double amplitude_m) {
  DriveRecord drive;
  drive.rig_id = rig_id;
  drive.campaign_id = "fxrig";
  drive.iteration = iteration;
  drive.noise_stream = 1000 + iteration;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m.resize(1024);
  for (Eigen::Index k = 0; k < 1024; ++k) {
    const double ramp = std::min(1.0, std::min<double>(k, 1023 - k) / 150.0);
    drive.drive_m[k] = amplitude_m * ramp * std::sin(2.0 * 3.14159265358979 * 4.0 * k / 1024.0);
  }
  return drive;
}

// Polls until `predicate` holds (true) or `timeout` passes (false).
template <typename Predicate>
bool Eventually(Predicate predicate, milliseconds timeout = milliseconds(30000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return true;
}

std::size_t Files(const std::string& dir) {
  std::size_t n = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) n += entry.is_regular_file();
  return n;
}

class FileExchangeRigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = rigloop::testing::TempDir("fxrig");
    options_.exchange_dir = dir_;
    options_.poll = milliseconds(10);
  }
  std::string dir_;
  FileExchangeRigOptions options_;
  rig_sim::Msp25Config config_ = Rig();
};

TEST_F(FileExchangeRigTest, ADriveIsAnsweredWithTheSimulatorsResponseAndFiledAsDone) {
  FileExchangeRig rig(Info(config_), options_, Logger("fxrig"));
  rig_sim::Msp25Rig plant(config_);
  StandinControllerOptions controller_options;
  controller_options.exchange_dir = dir_;
  controller_options.poll = milliseconds(10);
  StandinController controller(plant, controller_options, Logger("standin"));
  std::thread controlling([&controller] { controller.Run(); });

  const DriveRecord drive = Drive(config_.rig_id, 2, 0.01);
  const ResponseRecord response = rig.Play(drive);
  controller.Stop();
  controlling.join();
  ASSERT_FALSE(response.rejected) << response.error;
  EXPECT_EQ(response.drive_checksum, DriveChecksum(drive.drive_m));
  EXPECT_EQ(rig.drives_written(), 1);
  EXPECT_EQ(controller.played(), 1);
  // The replay rig-sim would give (same noise stream), but for the two quantisations: the drive
  // file (SHORT_INTEGER, 10 mm peak: 0.15 um) and the response file (0.15 um). The LVDT rounds
  // to its 3.8 um step, so a sample near a step's edge may land one step away; most do not.
  rig_sim::Msp25Rig local(config_);
  rig_sim::PlayOptions play;
  play.noise_stream = drive.noise_stream;
  const rig_sim::PlantResponse expected = local.Play(drive.drive_m, 1024.0, play);
  const double lvdt_step = 2.0 * 0.125 / 65536.0;
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.displacement_m, expected.displacement_m,
                                           lvdt_step + 0.5e-6));
  const double rms = std::sqrt((response.displacement_m - expected.displacement_m).squaredNorm() /
                               1024.0);
  EXPECT_LT(rms, 0.3 * lvdt_step);
  std::printf("bridge vs rig-sim response: max %.3g m, rms %.3g m\n",
              (response.displacement_m - expected.displacement_m).cwiseAbs().maxCoeff(), rms);
  ASSERT_EQ(response.force_n.size(), 1024);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(response.force_n, expected.force_n, 5.0));
  // Drive, ticket and response went to done/; nothing is left in outbox, inbox or tmp.
  const ExchangeLayout& layout = rig.layout();
  EXPECT_EQ(Files(layout.done), 3u);
  EXPECT_TRUE(fs::is_empty(layout.outbox));
  EXPECT_TRUE(fs::is_empty(layout.inbox));
  EXPECT_EQ(Files(layout.tmp), 0u);

  // Asked again (a re-sent drive): answered from done/, not written again.
  const ResponseRecord again = rig.Play(drive);
  ASSERT_FALSE(again.rejected) << again.error;
  EXPECT_EQ(rig.drives_written(), 1);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(again.displacement_m, response.displacement_m, 0.0));
}

TEST_F(FileExchangeRigTest, ADriveBeyondTheLimitsNeverReachesTheOutbox) {
  FileExchangeRig rig(Info(config_), options_, Logger("fxrig"));
  // Beyond the stroke (a slow half sine to 200 mm), beyond the velocity (40 Hz at 100 mm).
  for (const bool stroke : {true, false}) {
    DriveRecord drive = Drive(config_.rig_id, 3, 0.01);
    for (Eigen::Index k = 0; k < drive.drive_m.size(); ++k) {
      drive.drive_m[k] =
          stroke ? 0.2 * std::sin(3.14159265358979 * k / 1023.0)
                 : 0.1 * std::sin(2.0 * 3.14159265358979 * 40.0 * k / 1024.0) *
                       std::min(1.0, std::min<double>(k, 1023 - k) / 150.0);
    }
    const ResponseRecord response = rig.Play(drive);
    EXPECT_TRUE(response.rejected);
    EXPECT_NE(response.error.find(stroke ? "drive refused: stroke" : "drive refused: velocity"),
              std::string::npos)
        << response.error;
  }
  DriveRecord fast = Drive(config_.rig_id, 4, 0.01);
  fast.sample_rate_hz = 2048.0;
  EXPECT_TRUE(rig.Play(fast).rejected);
  EXPECT_EQ(rig.drives_written(), 0);
  EXPECT_EQ(Files(dir_), 0u);
}

TEST_F(FileExchangeRigTest, NoResponseInTimeIsRejectedNamingTheFileAndTheDriveWithdrawn) {
  options_.response_timeout_s = 0.3;
  FileExchangeRig rig(Info(config_), options_, Logger("fxrig"));
  const DriveRecord drive = Drive(config_.rig_id, 1, 0.01);
  const std::string stem = MakeTicket(drive, ExchangeFormat::kRpc3).stem;
  const auto started = std::chrono::steady_clock::now();
  const ResponseRecord response = rig.Play(drive);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_TRUE(response.rejected);
  EXPECT_NE(response.error.find("no response file " + rig.layout().inbox + "/" + stem + ".rsp within 0.3 s"),
            std::string::npos)
      << response.error;
  EXPECT_GE(waited, 0.3);
  EXPECT_TRUE(fs::exists(rig.layout().withdrawn + "/" + stem + ".drv"));
  EXPECT_TRUE(fs::is_empty(rig.layout().outbox));
}

TEST_F(FileExchangeRigTest, ABadResponseOrAControllersRefusalIsRejectedNamingTheFile) {
  FileExchangeRig rig(Info(config_), options_, Logger("fxrig"));
  const ExchangeLayout& layout = rig.layout();
  // The test is the controller: a response at the wrong rate for the first drive, a refusal for
  // the second.
  const DriveRecord first = Drive(config_.rig_id, 1, 0.01);
  const std::string stem = MakeTicket(first, ExchangeFormat::kRpc3).stem;
  auto answer = std::async(std::launch::async, [&] { return rig.Play(first); });
  ASSERT_TRUE(Eventually([&] { return fs::exists(layout.outbox + "/" + stem + ".drv"); }));
  WriteExchangeResponse(layout, stem, ExchangeFormat::kRpc3, 512.0, first.drive_m, {});
  const ResponseRecord refused = answer.get();
  EXPECT_TRUE(refused.rejected);
  const std::string file = layout.inbox + "/" + stem + ".rsp";
  EXPECT_NE(refused.error.find("response file " + file + " refused: sample rate 512 Hz"),
            std::string::npos)
      << refused.error;
  EXPECT_TRUE(fs::exists(layout.refused + "/" + stem + ".rsp"));
  EXPECT_TRUE(fs::exists(layout.refused + "/" + stem + ".drv"));  // not played again
  EXPECT_TRUE(fs::is_empty(layout.outbox));
  EXPECT_TRUE(fs::is_empty(layout.inbox));

  const DriveRecord second = Drive(config_.rig_id, 2, 0.01);
  const std::string second_stem = MakeTicket(second, ExchangeFormat::kRpc3).stem;
  answer = std::async(std::launch::async, [&] { return rig.Play(second); });
  ASSERT_TRUE(Eventually([&] { return fs::exists(layout.outbox + "/" + second_stem + ".drv"); }));
  WriteExchangeRefusal(layout, second_stem, "interlock: hydraulic pressure low");
  const ResponseRecord not_played = answer.get();
  EXPECT_TRUE(not_played.rejected);
  EXPECT_NE(not_played.error.find("the controller did not play drive file " + second_stem +
                                  ".drv: interlock: hydraulic pressure low"),
            std::string::npos)
      << not_played.error;
}

TEST_F(FileExchangeRigTest, ARestartedBridgeFindsItsPendingDriveAndNeverWritesItTwice) {
  const DriveRecord drive = Drive(config_.rig_id, 5, 0.01);
  const std::string stem = MakeTicket(drive, ExchangeFormat::kRpc3).stem;
  struct stat before {};
  {
    // The first bridge writes the drive and is stopped while it waits (as a killed one would
    // leave it: the drive pending in the outbox).
    FileExchangeRig first(Info(config_), options_, Logger("fxrig-1"));
    auto waiting = std::async(std::launch::async, [&] { return first.Play(drive); });
    const std::string path = first.layout().outbox + "/" + stem + ".drv";
    ASSERT_TRUE(Eventually([&] { return fs::exists(path); }));
    ASSERT_EQ(::stat(path.c_str(), &before), 0);
    first.Stop();
    const ResponseRecord stopped = waiting.get();
    EXPECT_TRUE(stopped.rejected);
    EXPECT_NE(stopped.error.find("stopped while waiting"), std::string::npos) << stopped.error;
    EXPECT_EQ(first.drives_written(), 1);
  }
  FileExchangeRig second(Info(config_), options_, Logger("fxrig-2"));
  rig_sim::Msp25Rig plant(config_);
  StandinControllerOptions controller_options;
  controller_options.exchange_dir = dir_;
  controller_options.poll = milliseconds(10);
  StandinController controller(plant, controller_options, Logger("standin"));
  auto answer = std::async(std::launch::async, [&] { return second.Play(drive); });
  // The pending file is the first bridge's, untouched, until the controller has played it.
  ASSERT_TRUE(controller.ServeOne());
  const ResponseRecord response = answer.get();
  ASSERT_FALSE(response.rejected) << response.error;
  EXPECT_EQ(second.drives_written(), 0);
  EXPECT_EQ(controller.played(), 1);
  struct stat after {};
  ASSERT_EQ(::stat((second.layout().done + "/" + stem + ".drv").c_str(), &after), 0);
  EXPECT_EQ(after.st_ino, before.st_ino);  // the same file, moved, never rewritten
  EXPECT_EQ(after.st_mtim.tv_nsec, before.st_mtim.tv_nsec);
}

}  // namespace
}  // namespace rigloop::services::bridge
