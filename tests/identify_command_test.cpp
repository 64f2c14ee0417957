// `rigloop identify` end to end: the JSON contract, the ranking, and bad input (one-line error,
// exit code 2, no partial JSON and no file written or replaced).
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace {

using rigloop::testing::DataPath;
using rigloop::testing::ProcessResult;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::TempDir;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// A second-order OE system driven by seeded white noise, as "t,u,y" with Ts = 0.01.
std::string SimulatedCsv(int n, bool constant_input = false) {
  std::mt19937 rng(42);
  std::normal_distribution<double> dist(0.0, 1.0);
  std::ostringstream out;
  out.precision(12);
  out << "t,u,y\n";
  double w1 = 0.0, w2 = 0.0, u1 = 0.0, u2 = 0.0;
  for (int t = 0; t < n; ++t) {
    const double u = constant_input ? 1.0 : dist(rng);
    const double w = 1.5 * w1 - 0.7 * w2 + u1 + 0.5 * u2;
    out << 0.01 * t << "," << u << "," << w + 0.1 * dist(rng) << "\n";
    w2 = w1;
    w1 = w;
    u2 = u1;
    u1 = u;
  }
  return out.str();
}

class IdentifyCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir_ + "/data.csv";
    WriteFile(data_, SimulatedCsv(600));
  }

  ProcessResult Identify(std::vector<std::string> args) {
    std::vector<std::string> argv = {RigloopExecutable(), "identify"};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProcess(argv, std::chrono::seconds(60));
  }

  // Exit 2, exactly one line on stderr containing `needle`, nothing on stdout.
  void ExpectBadInput(const ProcessResult& r, const std::string& needle) {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << "stdout: " << r.out;
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  }

  std::string dir_;
  std::string data_;
};

TEST_F(IdentifyCommandTest, JsonToStdoutFollowsTheContract) {
  const ProcessResult r = Identify({"--data", data_, "--model", "arx:2,2,1", "--model",
                                    "oe:2,2,1", "--estimation", "0:400", "--validation", "400:600",
                                    "--json", "-"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string& j = r.out;
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j.front(), '{');
  for (const char* key : {"\"schema\": \"rigloop.identify/1\"", "\"samples\": 600", "\"ts\": 0.01",
                          "\"structure\": \"OE\"", "\"noise_variance\"", "\"parameter_std\"",
                          "\"prediction1\"", "\"r2_percent\"", "\"aicc\"", "\"fpe\"", "\"wall_s\"",
                          "\"cpu_s\"", "\"ranking\"", "\"F\": [1,"}) {
    EXPECT_NE(j.find(key), std::string::npos) << key << " missing in " << j;
  }
  // Models in command-line order; OE (the true structure) ranks first on validation fit.
  EXPECT_LT(j.find("\"spec\": \"arx:2,2,1\""), j.find("\"spec\": \"oe:2,2,1\""));
  const auto ranking = j.substr(j.find("\"ranking\""));
  EXPECT_LT(ranking.find("oe:2,2,1"), ranking.find("arx:2,2,1")) << ranking;
  // The table went to stderr, ranked.
  EXPECT_NE(r.err.find("fit_sim%"), std::string::npos) << r.err;
  EXPECT_LT(r.err.find("oe:2,2,1"), r.err.find("arx:2,2,1"));
}

TEST_F(IdentifyCommandTest, JsonFileIsWrittenAndTableGoesToStdout) {
  const std::string out = dir_ + "/result.json";
  const ProcessResult r = Identify({"--data", data_, "--model", "bj:2,1,1,2,1", "--detrend",
                                    "mean", "--json", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("bj:2,1,1,2,1"), std::string::npos);
  const std::string j = ReadFile(out);
  EXPECT_NE(j.find("\"structure\": \"BJ\""), std::string::npos) << j;
  EXPECT_EQ(j.back(), '\n');
}

TEST_F(IdentifyCommandTest, RealDataRuns) {
  const ProcessResult r = Identify({"--data", DataPath("daisy_dryer.csv"), "--model", "arx:2,2,3",
                                    "--estimation", "0:500", "--validation", "500:1000",
                                    "--detrend", "mean", "--json", "-"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"samples\": 1000"), std::string::npos);
}

TEST_F(IdentifyCommandTest, BadInputIsOneLineExitTwoAndNoJson) {
  const std::string out = dir_ + "/kept.json";
  WriteFile(out, "previous result\n");
  const std::vector<std::string> json = {"--json", out};
  auto with_json = [&](std::vector<std::string> args) {
    args.insert(args.end(), json.begin(), json.end());
    return Identify(args);
  };
  // Orders too large for the data.
  WriteFile(dir_ + "/short.csv", SimulatedCsv(30));
  ExpectBadInput(with_json({"--data", dir_ + "/short.csv", "--model", "arx:1,1,1", "--model",
                            "bj:10,10,10,10,1"}),
                 "too large for the data");
  // A constant input.
  WriteFile(dir_ + "/constant.csv", SimulatedCsv(200, true));
  ExpectBadInput(with_json({"--data", dir_ + "/constant.csv", "--model", "oe:2,2,1"}), "constant");
  // NaN, with its line number.
  std::string text = SimulatedCsv(100);
  const auto line5 = [&text] {
    std::size_t p = 0;
    for (int i = 0; i < 4; ++i) p = text.find('\n', p) + 1;
    return p;
  }();
  text.replace(text.find(',', text.find(',', line5) + 1) + 1, 3, "nan");
  WriteFile(dir_ + "/nan.csv", text);
  ExpectBadInput(with_json({"--data", dir_ + "/nan.csv", "--model", "arx:2,2,1"}), "nan.csv:5:");
  // A missing column.
  ExpectBadInput(with_json({"--data", data_, "--output", "force", "--model", "arx:2,2,1"}),
                 "no channel 'force' (channels: 1 u, 2 y)");
  // A ragged CSV.
  WriteFile(dir_ + "/ragged.csv", "u,y\n1,2\n3,4\n5\n6,7\n");
  ExpectBadInput(with_json({"--data", dir_ + "/ragged.csv", "--model", "arx:1,1,1"}),
                 "ragged.csv:4: ragged row");
  // A time column that goes back was "not uniformly sampled"; now it says what is wrong.
  WriteFile(dir_ + "/back.csv", "t,u,y\n0,1,2\n0.01,2,1\n0.005,1,2\n0.03,2,1\n0.04,1,1\n");
  ExpectBadInput(with_json({"--data", dir_ + "/back.csv", "--model", "arx:1,1,1"}),
                 "back.csv: column 't' is not increasing at data row 3 (t = 0.005 after 0.01)");
  // Unknown and malformed specs.
  ExpectBadInput(with_json({"--data", data_, "--model", "tfest:2,2"}), "unknown model family");
  ExpectBadInput(with_json({"--data", data_, "--model", "arx:2,x,1"}), "malformed model spec");
  ExpectBadInput(with_json({"--data", data_, "--model", "arx:2,2"}), "needs 3 orders");
  ExpectBadInput(with_json({"--data", data_, "--model", "bj"}), "malformed model spec");
  // Bad ranges and files.
  ExpectBadInput(with_json({"--data", data_, "--model", "arx:2,2,1", "--estimation", "500:9000"}),
                 "exceeds");
  ExpectBadInput(with_json({"--data", dir_ + "/none.csv", "--model", "arx:2,2,1"}), "cannot read");
  ExpectBadInput(with_json({"--data", data_, "--model", "arx:2,2,1", "--detrend", "cubic"}),
                 "unknown detrend");
  // Issue "Reliability", finding 6: a UTF-8 BOM made `t` unrecognised and the time column was
  // fitted as the input (0.45 % instead of 87.94 %); --input y --output y "converged".
  WriteFile(dir_ + "/bom.csv", "\xEF\xBB\xBF" + SimulatedCsv(200));
  ExpectBadInput(with_json({"--data", dir_ + "/bom.csv", "--model", "arx:2,2,1"}),
                 "bom.csv:1: the file starts with a UTF-8 byte-order mark");
  ExpectBadInput(with_json({"--data", data_, "--input", "y", "--output", "y", "--model",
                            "arx:2,2,1"}),
                 "column 'y' is both an input and an output");
  ExpectBadInput(with_json({"--data", data_, "--input", "t", "--model", "arx:2,2,1"}),
                 "the time column 't' cannot be an input");
  // Nothing already written was lost or half-written.
  EXPECT_EQ(ReadFile(out), "previous result\n");
  // An unwritable --json is found before the fit, not after it with a temp-file name.
  ExpectBadInput(Identify({"--data", data_, "--model", "arx:2,2,1", "--json",
                           dir_ + "/no/such/dir/out.json"}),
                 "--json " + dir_ + "/no/such/dir/out.json: cannot write into");
  // A --json that is a directory was found only after the fit, exit 1 with the temp file's name.
  ExpectBadInput(Identify({"--data", data_, "--model", "arx:2,2,1", "--json", dir_}),
                 "--json " + dir_ + ": is a directory, not a file");
  // The same failures with --json - leave stdout empty (checked in ExpectBadInput).
  ExpectBadInput(Identify({"--data", data_, "--model", "arx:2,2", "--json", "-"}), "needs 3");
}

// --help lists every family of the registry (it listed the polynomial ones only), so a user sees
// ss:, ssest: and hw: with their options.
TEST_F(IdentifyCommandTest, HelpListsEveryModelFamily) {
  const ProcessResult r = Identify({"--help"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* usage : {"arx:na,nb,nk", "iv4:na,nb,nk", "armax:na,nb,nc,nk", "ararx:na,nb,nd,nk",
                            "oe:nb,nf,nk", "bj:nb,nc,nd,nf,nk", "pem:na,nb,nc,nd,nf,nk",
                            "ss:n[,horizon=i]", "ssest:n", "hw:nb,nf,nk[,in=NL][,out=NL]"}) {
    EXPECT_NE(r.out.find(usage), std::string::npos) << usage << " missing in " << r.out;
  }
}

// RPC III data: the same fit as from the CSV the file was converted from, channels by name or
// number, Ts from DELTA_T.
TEST_F(IdentifyCommandTest, FitsAnRpc3FileAsItsCsv) {
  const std::string rsp = dir_ + "/data.rsp";
  const ProcessResult convert = RunProcess({RigloopExecutable(), "convert", data_, rsp,
                                            "--data-type", "float"});
  ASSERT_EQ(convert.exit_code, 0) << convert.err;
  const ProcessResult from_csv = Identify({"--data", data_, "--model", "oe:2,2,1", "--json", "-"});
  const ProcessResult from_rpc = Identify({"--data", rsp, "--input", "1", "--output", "y",
                                           "--model", "oe:2,2,1", "--json", "-"});
  ASSERT_EQ(from_csv.exit_code, 0) << from_csv.err;
  ASSERT_EQ(from_rpc.exit_code, 0) << from_rpc.err;
  EXPECT_NE(from_rpc.out.find("\"ts\": 0.01"), std::string::npos) << from_rpc.out;
  const auto fit = [](const std::string& json) {
    const auto at = json.find("\"validation\": {");
    const auto sim = json.find("\"simulation\": ", at);
    return std::stod(json.substr(sim + 14));
  };
  // float32 samples: the fits agree to 1e-4 percentage points.
  EXPECT_NEAR(fit(from_rpc.out), fit(from_csv.out), 1e-4);
  ExpectBadInput(Identify({"--data", rsp, "--output", "z", "--model", "arx:2,2,1"}),
                 "no channel 'z' (channels: 1 u, 2 y)");
}

}  // namespace
