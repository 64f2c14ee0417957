// The rigloop command line: --version, --help, one-line errors with exit code 2, and the
// `dds ping` / `dds echo` round trip between two processes (domain 43).
#include <signal.h>

#include <chrono>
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

}  // namespace
}  // namespace rigloop
