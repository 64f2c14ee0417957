// `rigloop campaign` pointed at a campaign directory another campaign is running in is refused
// before it writes anything there: one line naming the holder, exit 2, every file of the
// directory as it was (docs/process_graph.md, "One campaign per rig"). The running campaign is
// played by this test holding the locks such a campaign holds: DIR/.front_end.lock (its front
// end, services::LockForFrontEnd) and DIR/.lock (its writer, the corrector node or the front
// end in process). Every path is tried: single-channel in process, as the process graph, with
// --attach and --resume; multi-channel in process, with its rig node as a process and
// --resume. Each refusal comes before any node starts or anything is played (DDS domains
// 215-216, loopback, never reached).
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "services/campaign/campaign_directory.hpp"
#include "tests/support/process.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::SourcePath;
using rigloop::testing::WriteText;

// Every file under `dir` but the lock files, by relative path, with its content.
std::map<std::string, std::string> Contents(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    const std::string name = fs::relative(entry.path(), dir).string();
    if (name == ".lock" || name == kFrontEndLockFile) continue;
    files[name] = entry.is_regular_file() ? ReadText(entry.path().string()) : "(directory)";
  }
  return files;
}

// The files added, removed or changed from `before` to `after`, named; "" when none.
std::string Changes(const std::map<std::string, std::string>& before,
                    const std::map<std::string, std::string>& after) {
  std::string changes;
  for (const auto& [name, text] : after) {
    const auto it = before.find(name);
    if (it == before.end()) changes += " added " + name;
    else if (it->second != text) changes += " changed " + name;
  }
  for (const auto& [name, text] : before) {
    if (!after.count(name)) changes += " removed " + name;
  }
  return changes;
}

// A multi-channel reference of the two-post's displacements (usable: recorded on the rig), in
// dir/two_post_reference.csv.
std::string TwoPostReference(const std::string& dir) {
  return rigloop::testing::WriteTwoPostReference(dir + "/two_post_reference.csv");
}

struct Case {
  std::string what;
  std::vector<std::string> args;  // after `rigloop campaign`
  std::string dir;                // the busy directory, with the running campaign's files
};

TEST(BusyCampaignDirectory, EveryPathIsRefusedBeforeItWritesAFile) {
  const std::string tmp = rigloop::testing::TempDir("busy_directory");
  const std::string loopback = SourcePath("config/dds/loopback.xml");
  // What the running campaigns' directories hold (their settings and rig, as a resume reads
  // them, and a recorded file of their own).
  const auto running = [&](const std::string& name, const std::string& settings,
                           const std::string& rig) {
    const std::string dir = tmp + "/" + name;
    fs::create_directories(dir + "/iterations");
    WriteText(dir + "/campaign.yaml", ReadText(settings));
    WriteText(dir + "/rig.yaml", ReadText(SourcePath(rig)));
    WriteText(dir + "/reference.csv", "the running campaign's reference\n");
    return dir;
  };
  const std::string reference = TwoPostReference(tmp);
  const std::string two_post_settings = WriteText(
      tmp + "/two_post.yaml",
      "controlled: [front.displacement, rear.displacement]\nidentification:\n  duration_s: "
      "10\ncorrection:\n  max_iterations: 0\n");
  const std::string two_post = SourcePath("config/rigs/two_post_halfcar.yaml");
  const std::string single = running("single", SourcePath("config/campaigns/default.yaml"),
                                     "config/rigs/msp25_bypass_closed.yaml");
  const std::string multi = running("multi", two_post_settings, "config/rigs/two_post_halfcar.yaml");

  const std::vector<Case> cases = {
      {"single-channel in process", {"--mode", "in-process", "--max-iterations", "0", "--out", single}, single},
      {"single-channel processes",
       {"--mode", "processes", "--max-iterations", "0", "--dds-profile", loopback,
        "--dds-domain", "215", "--out", single},
       single},
      {"single-channel --attach",
       {"--mode", "processes", "--attach", "--dds-profile", loopback, "--dds-domain", "216",
        "--out", single},
       single},
      {"single-channel --resume", {"--mode", "in-process", "--resume", single}, single},
      {"multi-channel in process",
       {"--rig", two_post, "--config", two_post_settings, "--reference", reference, "--out", multi},
       multi},
      {"multi-channel processes",
       {"--rig", two_post, "--config", two_post_settings, "--reference", reference, "--mode",
        "processes", "--dds-profile", loopback, "--dds-domain", "215", "--out", multi},
       multi},
      {"multi-channel --resume", {"--resume", multi, "--reference", reference}, multi},
  };
  // Its front end alone (its corrector not started yet), its writer alone (a corrector left
  // running by a killed --attach front end), both (a campaign in processes mode).
  const std::vector<std::vector<std::string>> held = {
      {kFrontEndLockFile}, {".lock"}, {kFrontEndLockFile, ".lock"}};
  for (const std::vector<std::string>& files : held) {
    for (const Case& c : cases) {
      const std::map<std::string, std::string> before = Contents(c.dir);
      std::vector<std::unique_ptr<CampaignDirectoryLock>> locks;
      for (const std::string& file : files) {
        locks.push_back(std::make_unique<CampaignDirectoryLock>(
            c.dir, LockHolder("the-running-campaign"), file));
      }
      std::vector<std::string> argv = {RigloopExecutable(), "campaign"};
      argv.insert(argv.end(), c.args.begin(), c.args.end());
      const auto run = rigloop::testing::RunProcess(argv, std::chrono::seconds(300));
      const std::string what = c.what + ", holding " + files.front() +
                               (files.size() > 1 ? " and " + files.back() : "");
      EXPECT_EQ(run.exit_code, 2) << what << ":\n" << run.err;
      EXPECT_NE(run.err.find("is being written by campaign the-running-campaign, pid "),
                std::string::npos)
          << what << ":\n" << run.err;
      EXPECT_EQ(run.err.find('\n'), run.err.size() - 1) << what << ": not one line:\n" << run.err;
      EXPECT_EQ(Changes(before, Contents(c.dir)), "") << what;
    }
  }
  // Once the running campaign has ended its directory is free again (the locks' files stay).
  EXPECT_EQ(CampaignDirectoryLock::Holder(single), "");
  EXPECT_EQ(CampaignDirectoryLock::Holder(single, kFrontEndLockFile), "");
  fs::remove_all(tmp);
}

// A refused campaign leaves nothing the user did not have (it left an empty .front_end.lock
// behind): refused for a directory that holds an earlier campaign, and for one whose writer's
// lock (DIR/.lock) is held, each path leaves the directory's files as they were and no lock
// file of its own. A directory the refused command made itself would be removed again; those
// refusals come from an attached corrector (multi_channel_corrector_test).
TEST(BusyCampaignDirectory, ARefusedCampaignLeavesNoLockFileBehind) {
  const std::string tmp = rigloop::testing::TempDir("refused_directory");
  const std::string single = tmp + "/single";
  fs::create_directories(single);
  WriteText(single + "/session_state.txt", "an earlier campaign's session\n");
  const std::string busy = tmp + "/busy";
  fs::create_directories(busy);
  const std::string two_post = SourcePath("config/rigs/two_post_halfcar.yaml");
  const std::string reference = TwoPostReference(tmp);
  struct Refused {
    std::string what;
    std::vector<std::string> args;
    std::string dir;
    std::string expected;
  };
  const std::vector<Refused> cases = {
      {"single-channel over an earlier campaign",
       {"--mode", "in-process", "--max-iterations", "0", "--out", single}, single,
       "holds an earlier campaign"},
      {"multi-channel over an earlier campaign",
       {"--rig", two_post, "--reference", reference, "--out", single}, single,
       "holds an earlier campaign"},
      {"single-channel, its writer's lock held",
       {"--mode", "in-process", "--max-iterations", "0", "--out", busy}, busy,
       "is being written by campaign the-corrector"},
  };
  CampaignDirectoryLock writer(busy, LockHolder("the-corrector"));
  for (const Refused& c : cases) {
    const std::map<std::string, std::string> before = Contents(c.dir);
    std::vector<std::string> argv = {RigloopExecutable(), "campaign"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto run = rigloop::testing::RunProcess(argv, std::chrono::seconds(300));
    EXPECT_EQ(run.exit_code, 2) << c.what << ":\n" << run.err;
    EXPECT_NE(run.err.find(c.expected), std::string::npos) << c.what << ":\n" << run.err;
    EXPECT_EQ(Changes(before, Contents(c.dir)), "") << c.what;
    EXPECT_FALSE(fs::exists(c.dir + "/" + kFrontEndLockFile)) << c.what;
  }
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace rigloop::services
