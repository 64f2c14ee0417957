// A correction drive the rig refuses to play (its limits, a simulator's motion guard: the
// response comes back rejected with "drive refused: ...") ends the single-channel campaign
// "refused" with the best drive so far kept and the summary written, exit code 4, as the
// multi-channel campaign does; a rejection that is not a refusal of the drive (a response file
// the bridge refuses) still ends it "failed", resumable. A short in-process campaign on the
// simulated MSP25 (6 s of the bundled road, an 8 s identification run, one candidate).
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/campaign_directory.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/config/rig_config.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::SourcePath;

// The simulated rig, but correction drive `refuse_iteration` comes back rejected with `error`
// and is not played.
class RefusingRigPort final : public RigPort {
 public:
  RefusingRigPort(rig_sim::Plant& plant, std::uint32_t refuse_iteration, std::string error)
      : inner_(plant, "msp25-sim"), refuse_iteration_(refuse_iteration), error_(std::move(error)) {}
  const RigInfoRecord& info() const override { return inner_.info(); }
  ResponseRecord Play(const DriveRecord& drive) override {
    if (drive.kind == DriveKind::kCorrection && drive.iteration == refuse_iteration_) {
      ResponseRecord refused = ResponseTo(drive);
      refused.rejected = true;
      refused.error = error_;
      return refused;
    }
    return inner_.Play(drive);
  }

 private:
  PlantRigPort inner_;
  std::uint32_t refuse_iteration_;
  std::string error_;
};

class CampaignRefusal : public ::testing::Test {
 protected:
  void SetUp() override {
    const SignalCsv road = ReadReferenceCsv(SourcePath("config/references/road_profile_60s.csv"));
    reference_ = road.values.head(6 * 1024);
    rig_ = LoadRigConfig(SourcePath("config/rigs/msp25_bypass_closed.yaml"));
    settings_.campaign_id = "refusal-test";
    settings_.candidates = {"arx:4,3,1"};
    settings_.excitation.duration_s = 8.0;
    settings_.correction.tolerance_percent = 0.0;
    settings_.correction.stall_threshold = 0.0;
    settings_.correction.max_iterations = 3;
  }
  CampaignResult Run(RigPort& port, const CampaignSettings& settings,
                     CampaignObserver* observer = nullptr) {
    LocalIdentifier identifier;
    return CampaignRunner(port, identifier, settings).Run(reference_, observer);
  }

  Eigen::VectorXd reference_;
  rig_sim::Msp25Config rig_;
  CampaignSettings settings_;
};

TEST_F(CampaignRefusal, ARefusedCorrectionDriveEndsRefusedKeepingTheBestDrive) {
  const std::string why =
      "drive refused: the rig's velocity would reach 2.3 m/s against the limit 2 m/s (test)";
  rig_sim::Msp25Rig rig(rig_);
  RefusingRigPort port(rig, 2, why);
  const std::string dir = rigloop::testing::TempDir("campaign_refusal");
  CampaignDirectory directory(dir, rig.sample_rate_hz(), nullptr);
  const CampaignResult refused = Run(port, settings_, &directory);
  EXPECT_EQ(refused.outcome, CampaignOutcome::kRefused) << refused.message;
  EXPECT_EQ(ExitCode(refused.outcome), 4);
  EXPECT_NE(refused.message.find("iteration 2: the rig rejected the drive: " + why),
            std::string::npos)
      << refused.message;
  EXPECT_NE(refused.message.find("best drive kept (iteration"), std::string::npos)
      << refused.message;

  // The same campaign limited to the corrections before the refused one: the same iterations,
  // the same best drive, bit for bit, and the same replay count (the refused drive was not
  // played, so it is not counted and takes no noise stream).
  rig_sim::Msp25Rig plain_rig(rig_);
  PlantRigPort plain(plain_rig, "msp25-sim");
  CampaignSettings limited = settings_;
  limited.correction.max_iterations = 1;
  const CampaignResult before = Run(plain, limited);
  ASSERT_EQ(before.outcome, CampaignOutcome::kMaxIterations) << before.message;
  ASSERT_EQ(refused.iterations.size(), before.iterations.size());
  for (std::size_t k = 0; k < before.iterations.size(); ++k) {
    EXPECT_EQ(refused.iterations[k].metrics.rel_rms_error_percent,
              before.iterations[k].metrics.rel_rms_error_percent)
        << k;
  }
  ASSERT_EQ(refused.final_drive_m.size(), reference_.size());
  EXPECT_TRUE((refused.final_drive_m.array() == before.final_drive_m.array()).all());
  EXPECT_EQ(refused.final_rel_rms_error_percent, before.final_rel_rms_error_percent);
  EXPECT_EQ(refused.replays, before.replays);

  // Written as any ended campaign (its iterations recorded, unlike a failed one's): the summary
  // states it, the best drive is the drive file.
  EXPECT_TRUE(directory.WriteResult(refused));
  const std::string summary = CampaignSummaryJson(refused);
  EXPECT_NE(summary.find("\"status\": \"refused\""), std::string::npos) << summary;
  EXPECT_TRUE(std::filesystem::exists(dir + "/drive_final.csv"));
}

TEST_F(CampaignRefusal, ARejectionThatIsNoRefusalOfTheDriveStillFails) {
  rig_sim::Msp25Rig rig(rig_);
  RefusingRigPort port(rig, 2, "response file inbox/x.rsp refused: sample rate 512 Hz (test)");
  const CampaignResult failed = Run(port, settings_);
  EXPECT_EQ(failed.outcome, CampaignOutcome::kFailed) << failed.message;
  EXPECT_NE(failed.message.find("response file inbox/x.rsp refused"), std::string::npos)
      << failed.message;
}

}  // namespace
}  // namespace rigloop::services
