// The rigloop command line: --version, --help, one-line errors with exit code 2, and the
// `dds ping` / `dds echo` round trip between two processes (domain 43), kept apart from another
// partition's echo on the same domain and rig id (domain 225).
#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;

int CountLines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

TEST(Cli, VersionPrintsTheProjectVersion) {
  const auto result = RunProcess({RigloopExecutable(), "--version"});
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_EQ(result.out.rfind("rigloop ", 0), 0u) << result.out;
}

TEST(Cli, HelpListsTheSubcommands) {
  const auto result = RunProcess({RigloopExecutable(), "--help"});
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("dds"), std::string::npos) << result.out;
}

TEST(Cli, UnknownOptionIsOneLineErrorWithExitCode2) {
  const auto result = RunProcess({RigloopExecutable(), "dds", "ping", "--no-such-flag"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_EQ(CountLines(result.err), 1) << result.err;
  EXPECT_EQ(result.err.rfind("rigloop: error: ", 0), 0u) << result.err;
}

TEST(Cli, BadLogLevelIsRejected) {
  const auto result = RunProcess({RigloopExecutable(), "--log-level", "loud", "dds", "ping"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("loud"), std::string::npos) << result.err;
}

TEST(Cli, MissingProfileFileIsRefused) {
  const auto result =
      RunProcess({RigloopExecutable(), "dds", "echo", "--dds-profile", "/nonexistent.xml"});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("nonexistent.xml"), std::string::npos) << result.err;
}

// Issue "Reliability", finding 6: `dds echo --count 0` (documented "until Ctrl-C") exited 1
// after 60 s, and --timeout inf|nan|-1 exited 1 "timed out".
TEST(Cli, EchoTimeoutsAndCountsAreValidatedAndCountZeroRunsUntilStopped) {
  for (const char* bad : {"nan", "-1", "0"}) {
    const auto r = RunProcess({RigloopExecutable(), "dds", "echo", "--timeout", bad});
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.err;
    EXPECT_NE(r.err.find("--timeout must be a number of seconds > 0"), std::string::npos) << r.err;
  }
  const auto count = RunProcess({RigloopExecutable(), "dds", "echo", "--count", "-1"});
  EXPECT_EQ(count.exit_code, 2) << count.err;
  EXPECT_NE(count.err.find("--count must be >= 0"), std::string::npos) << count.err;
  const auto ping = RunProcess({RigloopExecutable(), "dds", "ping", "--timeout", "nan"});
  EXPECT_EQ(ping.exit_code, 2) << ping.err;
  // --count 0 and --timeout inf: no deadline; the echo runs until SIGTERM and exits 0.
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback.xml");
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--count", "0"}, {"--count", "2", "--timeout", "inf"}}) {
    std::vector<std::string> argv = {RigloopExecutable(), "dds", "echo", "--dds-profile", profile,
                                     "--dds-domain", "43"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    rigloop::testing::ChildProcess echo(argv, "cli_echo_until_stopped");
    // It must still run after its first seconds (a deadline of 0 or a NaN would end it at once).
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (std::chrono::steady_clock::now() < until && echo.Running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_TRUE(echo.Running()) << echo.Stderr();
    echo.Signal(SIGTERM);
    EXPECT_EQ(echo.Wait(std::chrono::milliseconds(20000)), 0) << echo.Stderr();
  }
}

TEST(Cli, PingEchoRoundTripBetweenTwoProcesses) {
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback.xml");
  rigloop::testing::ChildProcess echo({RigloopExecutable(), "dds", "echo", "--dds-profile",
                                       profile, "--dds-domain", "43", "--count", "1",
                                       "--timeout", "60"},
                                      "cli_echo");
  const auto ping = RunProcess({RigloopExecutable(), "dds", "ping", "--dds-profile", profile,
                                "--dds-domain", "43", "--samples", "200000", "--timeout", "60"},
                               std::chrono::seconds(90));
  EXPECT_EQ(ping.exit_code, 0) << ping.err;
  EXPECT_NE(ping.out.find("round trip ok: 200000 samples"), std::string::npos) << ping.out;
  EXPECT_EQ(echo.Wait(std::chrono::milliseconds(20000)), 0) << echo.Stderr();
}

// This run's partition (tests/support/test_partition.cpp) with a suffix: partitions of this run
// only, so another run of the suite cannot take part.
std::string RunPartition(const std::string& suffix) {
  const char* run = std::getenv("RIGLOOP_DDS_PARTITION");
  return std::string(run != nullptr ? run : "rigloop-test") + "-" + suffix;
}

TEST(Cli, BadPartitionNamesAreOneLineErrorsWithExitCode2) {
  for (const std::vector<std::string>& command :
       {std::vector<std::string>{"dds", "echo"}, {"dds", "ping"}, {"node", "rig-sim"},
        {"node", "bridge"}, {"node", "identifier"}, {"node", "corrector"}, {"campaign"}}) {
    std::vector<std::string> argv = {RigloopExecutable()};
    argv.insert(argv.end(), command.begin(), command.end());
    argv.push_back("--help");
    const auto help = RunProcess(argv);
    EXPECT_NE(help.out.find("--dds-partition"), std::string::npos) << command.back();
  }
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"run*", "wildcard '*'"},      {"run?", "wildcard '?'"},
      {"[ab]", "wildcard '['"},      {"a,b", "not a list"},
      {"a\tb", "control character"}, {std::string(129, 'x'), "at most 128"}};
  for (const auto& [name, why] : bad) {
    const auto r = RunProcess({RigloopExecutable(), "dds", "echo", "--dds-partition", name});
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.err;
    EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
  }
  // The same from the environment, named as such.
  const auto env = RunProcess({"/usr/bin/env", "RIGLOOP_DDS_PARTITION=run*", RigloopExecutable(),
                               "dds", "ping", "--timeout", "1"});
  EXPECT_EQ(env.exit_code, 2) << env.err;
  EXPECT_NE(env.err.find("RIGLOOP_DDS_PARTITION: DDS partition name 'run*' holds the wildcard"),
            std::string::npos)
      << env.err;
  EXPECT_EQ(CountLines(env.err), 1) << env.err;
  // Empty or white space only is the default partition (it overrides the environment), named
  // in the start line; a rig id nobody pings, so it answers no other run.
  for (const char* blank : {"", "  "}) {
    const auto r = RunProcess({RigloopExecutable(), "dds", "echo", "--dds-partition", blank,
                               "--dds-domain", "43", "--rig-id", "nobody-pings-this",
                               "--timeout", "0.2"});
    EXPECT_EQ(r.exit_code, 1) << r.err;  // timed out, as asked
    EXPECT_NE(r.err.find("(domain 43, the default partition)"), std::string::npos) << r.err;
  }
}

// Two echoes on one domain with one rig id, in two partitions: pings in one partition are
// answered by its echo alone, and the other echo never sees their drives. Three round trips, so
// that a leak would be seen even if the other echo matched the ping's writer late. What the test
// needs of the domain is only that both partitions share it; its own id (not 43, which the other
// tests here share) keeps its four participants out of theirs, as every DDS test has its own,
// and the partitions of this run keep it apart from other runs on the machine.
constexpr const char* kPartitionsDomain = "225";
TEST(Cli, APingIsAnsweredOnlyByTheEchoInItsOwnPartition) {
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback.xml");
  const std::string mine = RunPartition("mine"), other = RunPartition("other");
  rigloop::testing::ChildProcess other_echo(
      {RigloopExecutable(), "dds", "echo", "--dds-profile", profile, "--dds-domain",
       kPartitionsDomain, "--dds-partition", other, "--count", "0"},
      "cli_echo_other");
  rigloop::testing::ChildProcess echo(
      {RigloopExecutable(), "dds", "echo", "--dds-profile", profile, "--dds-domain",
       kPartitionsDomain, "--dds-partition", mine, "--count", "3", "--timeout", "60"},
      "cli_echo_mine");
  const auto ping = RunProcess({RigloopExecutable(), "dds", "ping", "--dds-profile", profile,
                                "--dds-domain", kPartitionsDomain, "--dds-partition", mine,
                                "--samples", "20000", "--repeat", "3", "--timeout", "60"},
                               std::chrono::seconds(90));
  EXPECT_EQ(ping.exit_code, 0) << ping.err;
  EXPECT_NE(ping.out.find("verified 3 times"), std::string::npos) << ping.out;
  EXPECT_EQ(echo.Wait(std::chrono::milliseconds(20000)), 0) << echo.Stderr();
  EXPECT_NE(echo.Stderr().find("received drive"), std::string::npos) << echo.Stderr();
  EXPECT_NE(echo.Stderr().find("partition '" + mine + "'"), std::string::npos) << echo.Stderr();
  // The other echo is alive and reachable in its own partition (a positive control: its
  // silence above is not that of a node that never started) ...
  const auto other_ping = RunProcess({RigloopExecutable(), "dds", "ping", "--dds-profile", profile,
                                      "--dds-domain", kPartitionsDomain, "--dds-partition", other,
                                      "--samples", "1000", "--seed", "7", "--timeout", "60"},
                                     std::chrono::seconds(90));
  EXPECT_EQ(other_ping.exit_code, 0) << other_ping.err;
  ASSERT_TRUE(other_echo.Running()) << other_echo.Stderr();
  other_echo.Signal(SIGTERM);
  EXPECT_EQ(other_echo.Wait(std::chrono::milliseconds(20000)), 0) << other_echo.Stderr();
  // ... and it received that drive and no drive of the first partition's pings (campaigns
  // ping-1-0..2).
  const std::string log = other_echo.Stderr();
  EXPECT_NE(log.find("received drive 0 of campaign ping-7-0"), std::string::npos) << log;
  EXPECT_EQ(log.find("campaign ping-1-"), std::string::npos) << log;
  EXPECT_NE(log.find("partition '" + other + "'"), std::string::npos) << log;
}

// A processes-mode campaign starts its nodes in its own partition: given on their command lines
// (the option wins over an inherited $RIGLOOP_DDS_PARTITION) and named in their start lines.
TEST(Cli, AProcessesCampaignStartsItsNodesInItsPartition) {
  const std::string partition = RunPartition("campaign");
  const std::string dir = rigloop::testing::TempDir("cli_campaign_partition") + "/campaign";
  rigloop::testing::ChildProcess campaign(
      {"/usr/bin/env", "RIGLOOP_DDS_PARTITION=" + RunPartition("not-this-one"),
       RigloopExecutable(), "campaign", "--mode", "processes", "--dds-domain", "43",
       "--dds-partition", partition, "--rig-id", partition, "--out", dir},
      "cli_campaign_partition");
  for (const char* node : {"rig-sim", "identifier", "corrector"}) {
    EXPECT_TRUE(rigloop::testing::WaitForText(dir + "/logs/" + node + ".log",
                                              "(domain 43, partition '" + partition + "')",
                                              std::chrono::seconds(60)))
        << node << ": " << rigloop::testing::ReadText(dir + "/logs/" + node + ".log")
        << "\ncampaign: " << campaign.Stderr();
    EXPECT_NE(rigloop::testing::FindProcess({"node", node, "--dds-partition", partition}), -1)
        << node;
  }
  EXPECT_NE(campaign.Stderr().find("(domain 43, partition '" + partition + "')"),
            std::string::npos)
      << campaign.Stderr();
  campaign.Signal(SIGTERM);
  EXPECT_EQ(campaign.Wait(std::chrono::milliseconds(60000)), 130) << campaign.Stderr();
}

// A bad input is one line on stderr that names it, exit code 2, and stdout empty.
void ExpectBadInput(const rigloop::testing::ProcessResult& r, const std::string& message) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.err, "rigloop: error: " + message + "\n");
  EXPECT_EQ(r.out, "");
}

std::string WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Runs argv as user and group 65534 (nobody), stdout and stderr captured, for at most 120 s.
// @pre running as root (the test skips otherwise).
rigloop::testing::ProcessResult RunAsNobody(const std::vector<std::string>& argv,
                                            const std::string& scratch) {
  const std::string out_path = scratch + "/nobody.out", err_path = scratch + "/nobody.err";
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out < 0 || err < 0 || ::dup2(out, 1) < 0 || ::dup2(err, 2) < 0) ::_exit(126);
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(126);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  rigloop::testing::ProcessResult r;
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!r.timed_out && WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  std::ifstream out(out_path), err(err_path);
  r.out.assign(std::istreambuf_iterator<char>(out), std::istreambuf_iterator<char>());
  r.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return r;
}

// Whether user and group 65534 may access path with mode (access(2)'s R_OK, X_OK ...): a build
// under a directory closed to others (a clone in /root, mode 700) is not reachable by them.
bool NobodyCanAccess(const std::string& path, int mode) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(126);
    ::_exit(::access(path.c_str(), mode) == 0 ? 0 : 1);
  }
  int status = 0;
  return pid > 0 && ::waitpid(pid, &status, 0) == pid && WIFEXITED(status) &&
         WEXITSTATUS(status) == 0;
}

// Output files go through a temporary file and a rename; in a sticky directory (mode 1777, as
// /tmp) the rename over another user's file fails with EPERM, which came after the work (exit 1,
// "cannot rename ..."). Now: one line naming the option, the owner and the directory, exit 2,
// before the work, the file as it was and no temporary file. A directory the user cannot write
// is refused the same way. As another user: needs root (permissions do not bite root itself).
TEST(Cli, AnotherUsersFileInAStickyDirectoryIsRefusedFirst) {
  if (::geteuid() != 0) {
    GTEST_SKIP() << "needs root to run rigloop as a second user (uid 65534)";
  }
  const std::string dir = rigloop::testing::TempDir("cli_sticky");
  ASSERT_EQ(::chmod(dir.c_str(), 0755), 0);
  const std::string sticky = dir + "/sticky";
  std::filesystem::create_directory(sticky);
  ASSERT_EQ(::chmod(sticky.c_str(), 01777), 0);
  const std::string input = WriteText(sticky + "/in.csv", "t,u\n0,1\n0.001,2\n");
  const std::string kept = WriteText(sticky + "/kept.csv", "root's file\n");
  ASSERT_EQ(::chmod(input.c_str(), 0644), 0);
  ASSERT_EQ(::chmod(kept.c_str(), 0644), 0);
  const std::string exe = RigloopExecutable();
  if (!NobodyCanAccess(exe, X_OK) || !NobodyCanAccess(input, R_OK)) {
    GTEST_SKIP() << exe << " or " << input
                 << " is not reachable by uid 65534 (a directory above it is closed to others, "
                    "e.g. a clone under /root)";
  }
  const std::string refusal =
      ": cannot replace it: it belongs to user 0 and " + sticky +
      " is sticky (only a file's owner may replace it there)";
  ExpectBadInput(RunAsNobody({exe, "convert", input, kept}, dir), "OUT " + kept + refusal);
  ExpectBadInput(RunAsNobody({exe, "reference", "--duration", "5", "--out", kept}, dir),
                 "--out " + kept + refusal);
  EXPECT_EQ(ReadText(kept), "root's file\n");
  // A file of its own there it may replace (nothing else changed: the check is the owner's).
  const rigloop::testing::ProcessResult own =
      RunAsNobody({exe, "convert", input, sticky + "/own.csv"}, dir);
  EXPECT_EQ(own.exit_code, 0) << own.err;
  const rigloop::testing::ProcessResult again =
      RunAsNobody({exe, "convert", input, sticky + "/own.csv"}, dir);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  // A directory it cannot write at all.
  const std::string closed = dir + "/closed";
  std::filesystem::create_directory(closed);
  ASSERT_EQ(::chmod(closed.c_str(), 0755), 0);
  ExpectBadInput(RunAsNobody({exe, "convert", input, closed + "/out.csv"}, dir),
                 "OUT " + closed + "/out.csv: cannot write into " + closed +
                     " (Permission denied)");
  // Nothing half-written: no temporary file anywhere.
  for (const std::string& d : {sticky, closed}) {
    for (const auto& entry : std::filesystem::directory_iterator(d)) {
      EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
          << entry.path();
    }
  }
}

// An output path that is a directory, or under a file, was found only when the result was
// renamed into place (exit 1, "cannot rename <temp> to ..."), after the work, and a campaign's
// --out that is a file ended in std::filesystem's "cannot create directories" (exit 1). Now
// every command names the option and the path in one line, exit 2, before it works.
TEST(Cli, OutputPathsThatCannotBeWrittenAreRefusedFirst) {
  const std::string dir = rigloop::testing::TempDir("cli_output_paths");
  const std::string file = WriteText(dir + "/kept.csv", "t,u\n0,1\n0.001,2\n");
  const std::string rig = rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml");
  const std::string road = rigloop::testing::SourcePath("config/rigs/two_post_halfcar.yaml");
  const std::string exe = RigloopExecutable();
  ExpectBadInput(RunProcess({exe, "reference", "--duration", "5", "--out", dir}),
                 "--out " + dir + ": is a directory, not a file");
  ExpectBadInput(RunProcess({exe, "reference", "--duration", "5", "--out", file + "/r.csv"}),
                 "--out " + file + "/r.csv: cannot write into " + file + " (not a directory)");
  // A name that fits the directory but not with the temporary file's suffix (atomic_file).
  const std::string long_name = dir + "/" + std::string(240, 'a') + ".csv";
  ExpectBadInput(RunProcess({exe, "reference", "--duration", "5", "--out", long_name}),
                 "--out " + long_name + ": file name too long (244 bytes; at most 228 here)");
  ExpectBadInput(RunProcess({exe, "convert", file, dir}), "OUT " + dir + ": is a directory, not a file");
  ExpectBadInput(RunProcess({exe, "convert", file, dir + "/none/x.rsp"}),
                 "OUT " + dir + "/none/x.rsp: cannot write into " + dir + "/none (no such directory)");
  ExpectBadInput(RunProcess({exe, "report", dir, "--out", dir}),
                 "--out " + dir + ": is a directory, not a file");
  ExpectBadInput(RunProcess({exe, "campaign", "--mode", "in-process", "--rig", rig, "--out", file}),
                 "--out " + file + ": is a file, not a directory");
  ExpectBadInput(RunProcess({exe, "campaign", "--mode", "in-process", "--rig", rig, "--out",
                             file + "/sub/c"}),
                 "--out " + file + "/sub/c: cannot make it: " + file + " is a file, not a directory");
  std::ostringstream road_csv;  // 4 s of a 2 Hz sine, faded in and out, on both wheels
  road_csv.precision(12);
  road_csv << "t,front.displacement,rear.displacement\n";
  for (int k = 0; k < 4096; ++k) {
    const double fade = std::sin(M_PI * k / 4095.0);
    const double x = 0.001 * fade * fade * std::sin(2 * M_PI * 2 * k / 1024.0);
    road_csv << k / 1024.0 << "," << x << "," << -x << "\n";
  }
  const std::string reference = WriteText(dir + "/road_reference.csv", road_csv.str());
  ExpectBadInput(RunProcess({exe, "campaign", "--rig", road, "--reference", reference, "--out", file}),
                 "--out " + file + ": is a file, not a directory");
  EXPECT_EQ(ReadText(file), "t,u\n0,1\n0.001,2\n");  // nothing written over it
  std::filesystem::remove_all(dir);
}

// `reference` named the synthesis' fields, not its options ("taper_s must be >= 0 and shorter
// than half the duration" for --duration 2, "band_high_hz must lie in (band_low_hz, fs/2)"), and
// --duration 1e9 ended in std::bad_alloc, exit 1. Now each names the option and its value.
TEST(Cli, ReferenceErrorsNameTheOptionAndItsValue) {
  const std::string dir = rigloop::testing::TempDir("cli_reference_options");
  const std::string out = WriteText(dir + "/kept.csv", "earlier\n");
  const auto reference = [&out](std::vector<std::string> args) {
    args.insert(args.begin(), {RigloopExecutable(), "reference"});
    args.insert(args.end(), {"--out", out});
    return RunProcess(args);
  };
  ExpectBadInput(reference({"--duration", "2"}),
                 "--duration 2 s: must be longer than 2 s (the profile fades in and out over 1 s "
                 "at each end)");
  ExpectBadInput(reference({"--duration", "nan"}), "--duration nan: must be a finite number > 0 (s)");
  ExpectBadInput(reference({"--duration", "1e9"}),
                 "--duration 1e+09 s at --rate 1024 Hz is 1.024e+12 samples, beyond the 1e+08 "
                 "this command writes");
  ExpectBadInput(reference({"--rate", "0"}), "--rate 0: must be a finite number > 0 (Hz)");
  ExpectBadInput(reference({"--band-high", "600"}),
                 "--band-high 600: must lie between --band-low (0.3 Hz) and half --rate (512 Hz)");
  ExpectBadInput(reference({"--peak-velocity", "-1"}),
                 "--peak-velocity -1: must be a finite number > 0 (m/s)");
  ExpectBadInput(reference({"--stroke", "inf"}), "--stroke inf: must be a finite number > 0 (m)");
  ExpectBadInput(reference({"--kind", "sweep", "--sweep-start", "0"}),
                 "--sweep-start 0: must be a finite number > 0 (Hz)");
  ExpectBadInput(reference({"--kind", "sweep", "--sweep-end", "1000"}),
                 "--sweep-end 1000: must lie between --sweep-start (1 Hz) and half --rate (512 Hz)");
  EXPECT_EQ(ReadText(out), "earlier\n");
  std::filesystem::remove_all(dir);
}

// `reference` printed its result line on stderr, where `simulate` and `convert` print theirs on
// stdout: a script reading stdout got nothing. Now the line is on stdout and stderr is empty.
TEST(Cli, ReferencePrintsItsResultLineOnStdout) {
  const std::string dir = rigloop::testing::TempDir("cli_reference_result");
  const std::string out = dir + "/r.csv";
  const auto made = RunProcess({RigloopExecutable(), "reference", "--duration", "5", "--out", out});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_EQ(made.out.rfind("reference: 5120 samples at 1024 Hz, peak ", 0), 0u) << made.out;
  EXPECT_NE(made.out.find("-> " + out), std::string::npos) << made.out;
  EXPECT_EQ(CountLines(made.out), 1) << made.out;
  EXPECT_EQ(made.err, "") << made.err;
  EXPECT_TRUE(std::filesystem::exists(out));
  std::filesystem::remove_all(dir);
}

// CLI11 took --seed -1 and --seed 99999999999999999999 for a std::uint64_t and wrapped both to
// 2^64 - 1 (the same "random" reference for both, exit 0); the nodes' "-1" meant "the config's".
TEST(Cli, ASeedMustBeAWholeNumberInRange) {
  const std::string dir = rigloop::testing::TempDir("cli_seed");
  const std::string rig = rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml");
  const std::string exe = RigloopExecutable();
  ExpectBadInput(RunProcess({exe, "reference", "--seed", "-1", "--out", dir + "/r.csv"}),
                 "--seed: a seed is a whole number from 0 to 18446744073709551615, not '-1' (see "
                 "--help)");
  ExpectBadInput(RunProcess({exe, "reference", "--seed", "99999999999999999999", "--out",
                             dir + "/r.csv"}),
                 "--seed: a seed is a whole number from 0 to 18446744073709551615, not "
                 "'99999999999999999999' (see --help)");
  ExpectBadInput(RunProcess({exe, "simulate", "--rig", rig, "--drive", dir + "/none.csv", "--seed",
                             "-2", "--out", dir + "/o.csv"}),
                 "--seed: a seed is a whole number from 0 to 18446744073709551615, not '-2' (see "
                 "--help)");
  // The nodes' seeds (a long long, -1 inside for "the config's"): the stand-in controller, which
  // makes no DDS participant (node rig-sim takes the same check), would run until stopped
  // without the check, hence the short deadline.
  ExpectBadInput(RunProcess({exe, "node", "standin-controller", "--rig", rig, "--exchange",
                             dir + "/exchange", "--seed", "-1"},
                            std::chrono::seconds(20)),
                 "--seed: a seed is a whole number from 0 to 9223372036854775807, not '-1' (see "
                 "--help)");
  EXPECT_FALSE(std::filesystem::exists(dir + "/r.csv"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rigloop
