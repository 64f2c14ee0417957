// `rigloop simulate` end to end: a good drive gives the response columns; malformed drive files
// give a one-line error with the line number and exit code 2, and no output file.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::testing {
namespace {

std::string Write(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

ProcessResult Simulate(const std::string& drive, const std::string& out,
                       std::vector<std::string> extra = {}) {
  std::vector<std::string> argv = {RigloopExecutable(), "simulate", "--rig",
                                   SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--drive",
                                   drive, "--out", out};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return RunProcess(argv, std::chrono::seconds(60));
}

std::string SineCsv(bool with_t, int n) {
  std::ostringstream s;
  s << (with_t ? "t,drive\n" : "drive\n");
  s.precision(10);
  for (int k = 0; k < n; ++k) {
    const double t = k / 1024.0;
    if (with_t) s << t << ",";
    s << 0.005 * std::sin(2 * M_PI * 5 * t) << "\n";
  }
  return s.str();
}

TEST(SimulateCli, WritesResponseColumnsAndAllStates) {
  const std::string dir = TempDir("simulate_ok");
  const std::string drive = Write(dir, "drive.csv", SineCsv(true, 512));
  const std::string out = dir + "/out.csv";
  const ProcessResult r = Simulate(drive, out, {"--all-states", "--seed", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "t,drive,displacement,force,spool,pressure_a,pressure_b,velocity");
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 512);

  // Without t the rate comes from --rate; the same seed gives the same file.
  const std::string drive_no_t = Write(dir, "drive_no_t.csv", SineCsv(false, 512));
  const std::string out2 = dir + "/out2.csv";
  ASSERT_EQ(Simulate(drive_no_t, out2, {"--rate", "1024", "--all-states", "--seed", "3"}).exit_code,
            0);
  std::ifstream a(out), b(out2);
  std::stringstream sa, sb;
  sa << a.rdbuf();
  sb << b.rdbuf();
  EXPECT_EQ(sa.str(), sb.str());
}

struct BadCase {
  const char* name;
  const char* csv;
  const char* expect;  // a piece of the message, with the line number
};

TEST(SimulateCli, MalformedDriveFilesGiveOneLineErrorsWithTheLineNumber) {
  const std::string dir = TempDir("simulate_bad");
  const BadCase cases[] = {
      {"text", "t,drive\n0,0\n0.0009765625,abc\n", ":3: column 'drive': 'abc' is not a number"},
      {"nan", "t,drive\n0,0\n0.0009765625,nan\n", ":3: column 'drive': NaN"},
      {"norows", "t,drive\n", "no data rows"},
      {"order", "t,drive\n0,0\n\n0.0009765625,0\n0.0009765625,0\n", ":5: t is not increasing"},
      {"columns", "t,drive\n0,0\n0.0009765625\n", ":3: ragged row: expected 2 fields"},
      {"header", "time,drive\n0,0\n", ":1: unexpected column 'time'"},
  };
  for (const BadCase& c : cases) {
    const std::string drive = Write(dir, std::string(c.name) + ".csv", c.csv);
    const std::string out = dir + "/" + c.name + "_out.csv";
    const ProcessResult r = Simulate(drive, out);
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name;
  }
  // No t and no --rate; a drive beyond the stroke limit.
  const std::string no_t = Write(dir, "no_t.csv", "drive\n0\n0\n");
  EXPECT_NE(Simulate(no_t, dir + "/x.csv").err.find("--rate"), std::string::npos);
  const std::string far = Write(dir, "far.csv", "drive\n0\n0.2\n");
  const ProcessResult r = Simulate(far, dir + "/far_out.csv", {"--rate", "1024"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("stroke"), std::string::npos) << r.err;
}

// An --out that is a directory, or under a file, was found only after the drive was played:
// exit 1 and a message naming the temporary file. Now one line naming --out, exit 2, before the
// drive is read (a road simulator's too), and an earlier output is kept.
TEST(SimulateCli, AnOutThatCannotBeWrittenIsRefusedBeforeTheDriveIsPlayed) {
  const std::string dir = TempDir("simulate_out");
  const std::string drive = Write(dir, "drive.csv", SineCsv(true, 512));
  const std::string kept = Write(dir, "kept.csv", "earlier output\n");
  const struct {
    std::string out, expect;
  } cases[] = {
      {dir, "--out " + dir + ": is a directory, not a file"},
      {kept + "/out.csv", "--out " + kept + "/out.csv: cannot write into " + kept +
                              " (not a directory)"},
      {dir + "/no/such/out.csv", "--out " + dir + "/no/such/out.csv: cannot write into " + dir +
                                     "/no/such (no such directory)"},
  };
  for (const std::string& rig : {std::string("config/rigs/msp25_bypass_closed.yaml"),
                                 std::string("config/rigs/two_post_halfcar.yaml")}) {
    for (const auto& c : cases) {
      const ProcessResult r = RunProcess({RigloopExecutable(), "simulate", "--rig",
                                          SourcePath(rig), "--drive", drive, "--out", c.out},
                                         std::chrono::seconds(60));
      EXPECT_EQ(r.exit_code, 2) << rig << " " << c.out << ": " << r.err;
      EXPECT_EQ(r.err, "rigloop: error: " + c.expect + "\n") << rig;
    }
  }
  std::ifstream in(kept);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "earlier output");
  std::filesystem::remove_all(dir);
}

std::string ColumnCsv(const std::vector<double>& x, double rate_hz) {
  std::ostringstream s;
  s << "t,drive\n";
  s.precision(12);
  for (std::size_t k = 0; k < x.size(); ++k) s << k / rate_hz << "," << x[k] << "\n";
  return s.str();
}

// Issue "Safety first", finding 1: a drive that jumps passed the old check (central differences,
// no rest) and drove the rig into its end stop at 3.38 m/s. Now refused before anything is
// played, in one line naming the quantity, the sample and the limit; no output file.
TEST(SimulateCli, DrivesThatJumpAreRefusedBeforeAnythingIsPlayed) {
  const std::string dir = TempDir("simulate_jumps");
  struct Case {
    const char* name;
    std::vector<double> x;
    const char* expect;
  };
  std::vector<double> alternating(2048);
  for (std::size_t k = 0; k < alternating.size(); ++k) alternating[k] = k % 2 ? -1e-3 : 1e-3;
  const Case cases[] = {
      {"constant_100mm", std::vector<double>(1024, 0.100),
       "velocity 102.4 m/s exceeds the limit 2 m/s at sample 0 (t = 0 s, the jump from rest"},
      {"constant_124_9mm", std::vector<double>(1024, 0.1249),
       "stroke 0.1249 m exceeds the limit 0.12 m at sample 0"},
      // +/-1 mm every sample: 2.048 m/s between samples, 0 by central differences.
      {"alternating", alternating, "velocity 2.048 m/s exceeds the limit 2 m/s at sample 1 "},
  };
  for (const Case& c : cases) {
    const std::string drive = Write(dir, std::string(c.name) + ".csv", ColumnCsv(c.x, 1024.0));
    const std::string out = dir + "/" + c.name + "_out.csv";
    const ProcessResult r = Simulate(drive, out);
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find("drive refused: "), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name;
  }
}

// Finding 2: a 5 mm, 0.5 Hz sine sampled at 64 Hz and below was played through steps (67.5 mm
// at 64 Hz, the end stop at <= 32 Hz). Now refused; with --resample it is resampled to the rig's
// 1024 Hz, and that drive is checked, played and written, and the rig follows the 5 mm sine.
TEST(SimulateCli, ADriveAtAnotherRateIsRefusedUnlessResampled) {
  const std::string dir = TempDir("simulate_rates");
  for (const double rate : {64.0, 32.0, 16.0, 8.0}) {
    std::vector<double> x(static_cast<std::size_t>(2 * rate) + 1);  // 2 s, ends at rest
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = 0.005 * std::sin(2 * M_PI * 0.5 * k / rate);
    const std::string name = "sine_" + std::to_string(static_cast<int>(rate));
    const std::string drive = Write(dir, name + ".csv", ColumnCsv(x, rate));
    const std::string out = dir + "/" + name + "_out.csv";
    const ProcessResult refused = Simulate(drive, out);
    EXPECT_EQ(refused.exit_code, 2) << refused.err;
    EXPECT_NE(refused.err.find("is sampled at " + std::to_string(static_cast<int>(rate)) +
                               " Hz but the rig plays at 1024 Hz"),
              std::string::npos)
        << refused.err;
    EXPECT_FALSE(std::filesystem::exists(out));

    const ProcessResult played = Simulate(drive, out, {"--resample"});
    ASSERT_EQ(played.exit_code, 0) << played.err;
    std::ifstream in(out);
    std::string line;
    std::getline(in, line);
    int rows = 0;
    double peak = 0.0;
    while (std::getline(in, line)) {
      ++rows;
      std::stringstream cells(line);
      std::string t, d, y;
      std::getline(cells, t, ',');
      std::getline(cells, d, ',');
      std::getline(cells, y, ',');
      peak = std::max(peak, std::abs(std::stod(y)));
    }
    EXPECT_EQ(rows, 2049) << rate;  // 2 s at 1024 Hz and the end sample
    EXPECT_NEAR(peak, 0.005, 0.5e-3) << rate << " Hz: the rig followed the resampled sine";
    EXPECT_EQ(played.out.find("END STOP"), std::string::npos) << played.out;
    EXPECT_NE(played.err.find("resampled from"), std::string::npos) << played.err;
  }
}

// The result line is a result: on stdout, whatever --log-level says (it went to stderr, where
// logs go, and `--log-level error` did not silence it); the resampling note is a log line.
TEST(SimulateCli, TheResultLineIsOnStdoutAndLogsFollowTheLogLevel) {
  const std::string dir = TempDir("simulate_streams");
  const std::string drive = Write(dir, "drive.csv", SineCsv(true, 512));
  const std::string out = dir + "/out.csv";
  const ProcessResult r = RunProcess(
      {RigloopExecutable(), "--log-level", "error", "simulate", "--rig",
       SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--drive", drive, "--out", out},
      std::chrono::seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(r.out.rfind("simulate: ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find(" -> " + out + "\n"), std::string::npos) << r.out;

  std::vector<double> x(129);  // 2 s at 64 Hz, resampled: the note is a log, silenced here
  const std::string slow = Write(dir, "slow.csv", ColumnCsv(x, 64.0));
  const ProcessResult quiet = RunProcess(
      {RigloopExecutable(), "--log-level", "error", "simulate", "--rig",
       SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--drive", slow, "--resample", "--out",
       dir + "/slow_out.csv"},
      std::chrono::seconds(60));
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err, "");
  EXPECT_EQ(quiet.out.rfind("simulate: ", 0), 0u) << quiet.out;
}

// Issue "Reliability", deliver 2: a long command stops on SIGINT within a second or two. simulate
// has nothing to poll between its start and its end, so the signal ends it at once (exit 130),
// and the output is not written, not even in part.
TEST(SimulateCli, ALongReplayStopsAtOnceOnSigint) {
  const std::string dir = TempDir("simulate_sigint");
  std::vector<double> x(600 * 1024);  // 10 minutes: about 9 s of CPU
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double t = static_cast<double>(k) / 1024.0;
    x[k] = 0.005 * std::sin(2 * M_PI * 0.5 * t) * std::min(1.0, std::min(t, 600.0 - t));
  }
  const std::string drive = Write(dir, "long.csv", ColumnCsv(x, 1024.0));
  const std::string out = dir + "/long_out.csv";
  ChildProcess simulate({RigloopExecutable(), "simulate", "--rig",
                         SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--drive", drive,
                         "--out", out},
                        "simulate_sigint");
  // Signal it once it has spent 1.5 s of CPU (reading the file, then replaying): polled, so a
  // loaded machine only makes the test slower.
  const auto cpu_s = [&simulate] {
    std::ifstream stat("/proc/" + std::to_string(simulate.pid()) + "/stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    const auto paren = text.rfind(')');
    if (paren == std::string::npos) return 0.0;
    std::istringstream fields(text.substr(paren + 2));
    std::string field;
    double ticks = 0;
    for (int i = 3; i <= 15 && fields >> field; ++i) {
      if (i >= 14) ticks += std::stod(field);  // utime, stime
    }
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (simulate.Running() && cpu_s() < 1.5 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(simulate.Running()) << "finished before the signal: the test says nothing";
  const auto signalled = std::chrono::steady_clock::now();
  simulate.Signal(SIGINT);
  EXPECT_EQ(simulate.Wait(std::chrono::milliseconds(30000)), 130) << simulate.Stderr();
  const double took =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
  EXPECT_LT(took, 2.0);
  EXPECT_FALSE(std::filesystem::exists(out));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
}

// RPC III in and out: a drive file in mm plays as the same drive in m from CSV (same seed), and an
// .rsp response holds the CSV's channels in mm within half a count; a drive channel in volts is
// refused unless --units says what it is.
TEST(SimulateCli, PlaysRpc3DriveFilesAndWritesRpc3Responses) {
  const std::string dir = TempDir("simulate_rpc3");
  const std::string csv = Write(dir, "drive.csv", SineCsv(true, 512));
  const ProcessResult convert = RunProcess({RigloopExecutable(), "convert", csv, dir + "/d.drv",
                                            "--units", "m", "--data-type", "float",
                                            "--time-type", "DRIVE"});
  ASSERT_EQ(convert.exit_code, 0) << convert.err;
  const ProcessResult a = Simulate(csv, dir + "/a.csv", {"--seed", "3"});
  const ProcessResult b = Simulate(dir + "/d.drv", dir + "/b.rsp", {"--seed", "3"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const ProcessResult back = RunProcess({RigloopExecutable(), "convert", dir + "/b.rsp",
                                         dir + "/b.csv"});
  ASSERT_EQ(back.exit_code, 0) << back.err;
  // The response's RPC III channel is in mm; a CSV holds SI values, so it comes back in metres.
  EXPECT_NE(back.out.find("2 displacement [m] (converted from mm, x 0.001)"), std::string::npos)
      << back.out;
  const auto column = [](const std::string& path, int index) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    std::vector<double> values;
    while (std::getline(in, line)) {
      std::stringstream cells(line);
      std::string cell;
      for (int c = 0; c <= index; ++c) std::getline(cells, cell, ',');
      values.push_back(std::stod(cell));
    }
    return values;
  };
  const std::vector<double> x_m = column(dir + "/a.csv", 2);
  std::vector<double> x_mm = column(dir + "/b.csv", 2);
  for (double& x : x_mm) x *= 1e3;
  ASSERT_EQ(x_m.size(), x_mm.size());
  double peak = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < x_m.size(); ++i) {
    peak = std::max(peak, std::abs(x_m[i] * 1e3));
    worst = std::max(worst, std::abs(x_mm[i] - x_m[i] * 1e3));
  }
  // Half a count of the .rsp (peak / 32752 / 2) plus one count of the simulated LVDT (16 bits on
  // +-125 mm: 3.81 um), which the float32 drive's 1e-10 m difference may tip across.
  EXPECT_LT(worst, peak / 32752 / 2 + 2 * 0.125 / 65536 * 1e3 * 1.001) << "peak " << peak;
  double samples_off = 0;
  for (std::size_t i = 0; i < x_m.size(); ++i) {
    samples_off += std::abs(x_mm[i] - x_m[i] * 1e3) > peak / 32752 / 2 + 1e-6 ? 1 : 0;
  }
  EXPECT_LT(samples_off, 0.05 * static_cast<double>(x_m.size()));

  const ProcessResult volts_convert =
      RunProcess({RigloopExecutable(), "convert", csv, dir + "/v.drv", "--units", "V"});
  ASSERT_EQ(volts_convert.exit_code, 0) << volts_convert.err;
  const ProcessResult volts = Simulate(dir + "/v.drv", dir + "/v.csv");
  EXPECT_EQ(volts.exit_code, 2);
  EXPECT_NE(volts.err.find("channel 'drive' is in 'V', not a length unit"), std::string::npos)
      << volts.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/v.csv"));
  EXPECT_EQ(Simulate(dir + "/v.drv", dir + "/v.csv", {"--units", "m"}).exit_code, 0);
  // Another extension: the format named, for the drive and for the response.
  std::filesystem::copy_file(dir + "/d.drv", dir + "/d.dat");
  EXPECT_EQ(Simulate(dir + "/d.dat", dir + "/c.csv").exit_code, 2);  // read as CSV: refused
  const ProcessResult named = Simulate(dir + "/d.dat", dir + "/c.out",
                                       {"--format", "rpc3", "--out-format", "rpc3", "--seed", "3"});
  ASSERT_EQ(named.exit_code, 0) << named.err;
  const ProcessResult named_back = RunProcess({RigloopExecutable(), "convert", dir + "/c.out",
                                               dir + "/c.csv", "--from", "rpc3"});
  EXPECT_EQ(named_back.exit_code, 0) << named_back.err;
}

}  // namespace
}  // namespace rigloop::testing
