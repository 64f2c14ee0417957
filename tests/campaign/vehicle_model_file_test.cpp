// What a correction.model nonlinear campaign keeps for --resume (services/campaign/vehicle_model
// and multi_channel_directory): vehicle_model_fit.txt read back bit for bit, a non-finite log
// factor refused naming its line; model_corrections.csv read back as written, a malformed line
// (empty, a field that is not a number) refused naming the file and the line; the progress
// lines leave the precision of the stream they share with the command. No simulation.
#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_config.hpp"
#include "services/campaign/multi_channel_directory.hpp"
#include "services/campaign/vehicle_model.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::ReadText;
using rigloop::testing::TempDir;
using rigloop::testing::WriteText;

// A fit of the two-post's parameters with seeded log factors (not a fitted one: no simulation).
VehicleModelFit SeededFit() {
  VehicleModelFit fit;
  fit.parameters = FittedVehicleParameters(rig_sim::RoadSimulatorConfig{});
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  fit.log_factors.resize(static_cast<Eigen::Index>(fit.parameters.size()));
  for (Eigen::Index j = 0; j < fit.log_factors.size(); ++j) fit.log_factors[j] = u(g);
  fit.initial_cost = 0.6365 + u(g);
  fit.final_cost = 0.00248 + u(g) * 1e-3;
  fit.linearisations = 6;
  fit.simulations = 121;
  fit.window_s = 10.0;
  fit.report = "Levenberg-Marquardt: max_iterations after 6 iterations";
  return fit;
}

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(VehicleModelFitFile, ReadBackBitForBitAndANonFiniteFactorRefused) {
  const VehicleModelFit fit = SeededFit();
  const std::string text = SerializeVehicleModelFit(fit);
  const VehicleModelFit back = DeserializeVehicleModelFit(text);
  EXPECT_EQ(back.parameters, fit.parameters);
  ASSERT_EQ(back.log_factors.size(), fit.log_factors.size());
  for (Eigen::Index j = 0; j < fit.log_factors.size(); ++j) {
    EXPECT_EQ(back.log_factors[j], fit.log_factors[j]) << j;  // 17 digits: the same bits
  }
  EXPECT_EQ(back.initial_cost, fit.initial_cost);
  EXPECT_EQ(back.final_cost, fit.final_cost);
  EXPECT_EQ(SerializeVehicleModelFit(back), text);
  // The fit accepts only points M simulates: a NaN or inf factor is not its own, and would make
  // a resumed campaign's model invalid with a message that names no file.
  for (const char* bad : {"nan", "inf", "-inf"}) {
    VehicleModelFit broken = fit;
    std::string edited = SerializeVehicleModelFit(broken);
    const std::string line = "log_factor " + fit.parameters[2] + " ";
    const auto at = edited.find(line);
    ASSERT_NE(at, std::string::npos);
    const auto end = edited.find('\n', at);
    edited.replace(at + line.size(), end - at - line.size(), bad);
    const std::string why = MessageOf([&] { DeserializeVehicleModelFit(edited); });
    EXPECT_NE(why.find("line 10: the log factor of " + fit.parameters[2] + " is not finite"),
              std::string::npos)
        << bad << ": " << why;
    EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  }
}

class ModelCorrectionsFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir("model_corrections_file");
    context_.rig_id = "two-post-sim";
    context_.sample_rate_hz = 1024.0;
    context_.drives = {"front.drive", "rear.drive"};
    resume_.vehicle_fit = SeededFit();
    correction::MultiChannelRecord played;
    played.index = 0;
    resume_.state.history = {played};
  }
  // Drive 1's correction from iteration 0 at gain 0.5, with seeded figures (17 digits).
  static ModelCorrectionRecord SecondCorrection() {
    ModelCorrectionRecord next;
    next.index = 1;
    next.base = 0;
    next.gain = 0.5;
    next.inner_runs = 9;
    next.inner_worst_percent = 0.71329876543210987;
    next.mismatch_percent = {3.9123456789012345, 3.3};
    return next;
  }
  std::string dir_;
  MultiChannelSummaryContext context_;
  std::vector<std::string> controlled_ = {"body.front.acceleration", "body.rear.acceleration"};
  MultiChannelResumePoint resume_;
};

// Written by the directory, read back by a resumed one: the same file; then a line left empty
// and a field that is not a number, each refused with the file and the line (they were an
// out-of-range read of an empty line and std::stoi's bare "stoi").
TEST_F(ModelCorrectionsFile, ReadBackAsWrittenAndAMalformedLineNamed) {
  {
    MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
    ModelCorrectionRecord rest;
    rest.index = 0;
    rest.inner_runs = 9;
    rest.inner_worst_percent = 4.0753178901234567;
    directory.OnModelCorrection(rest);
    directory.OnModelCorrection(SecondCorrection());
  }
  const std::string file = dir_ + "/model_corrections.csv";
  const std::string written = ReadText(file);
  {
    MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
    directory.ContinueFrom(resume_);
    ModelCorrectionRecord again;
    again.index = 2;
    again.base = 1;
    directory.OnModelCorrection(again);  // rewrites the file from what it read, plus this one
  }
  const std::string again = ReadText(file);
  ASSERT_GE(again.size(), written.size());
  EXPECT_EQ(again.substr(0, written.size()), written);

  const auto refusal = [&](const std::string& text) {
    WriteText(file, text);
    MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
    return MessageOf([&] { directory.ContinueFrom(resume_); });
  };
  std::string why = refusal(written + "\n");
  EXPECT_NE(why.find(file + ": line 4 has not 9 fields"), std::string::npos) << why;
  const std::string first_row = written.substr(written.find('\n') + 1);
  why = refusal(written.substr(0, written.find('\n') + 1) + "x" + first_row.substr(1));
  EXPECT_NE(why.find(file + ": line 2: 'x' is not a number"), std::string::npos) << why;
  why = refusal(written + "1.5,0,0.5,9,1,,,,\n");
  EXPECT_NE(why.find(file + ": line 4: '1.5' is not an iteration count"), std::string::npos)
      << why;
}

// A campaign directory written before refit replays (model_corrections.csv without the two refit
// columns) resumes: its corrections are read back as they were (they were refused as "line 2 has
// not 9 fields") and written again in the new layout, as a directory of this build writes them.
TEST_F(ModelCorrectionsFile, AFileWithoutTheRefitColumnsIsReadBack) {
  ModelCorrectionRecord rest;
  rest.index = 0;
  rest.inner_runs = 9;
  rest.inner_worst_percent = 4.0753178901234567;
  ModelCorrectionRecord next = rest;
  next.index = 1;
  next.gain = 0.5;
  next.inner_worst_percent = 0.71329876543210987;
  next.mismatch_percent = {3.9123456789012345, 3.3};
  const std::string file = dir_ + "/model_corrections.csv";
  {
    MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
    directory.OnModelCorrection(rest);
    directory.OnModelCorrection(next);
  }
  const std::string written = ReadText(file);
  // The same file as the build before wrote it: every line without its last two fields.
  std::string older;
  std::istringstream lines(written);
  for (std::string line; std::getline(lines, line);) {
    const std::size_t last = line.rfind(',');
    ASSERT_NE(last, std::string::npos);
    const std::size_t before = line.rfind(',', last - 1);
    ASSERT_NE(before, std::string::npos);
    older += line.substr(0, before) + "\n";
  }
  ASSERT_EQ(older.find("refit"), std::string::npos) << older;
  WriteText(file, older);
  {
    MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
    EXPECT_EQ(MessageOf([&] { directory.ContinueFrom(resume_); }), "");
    ModelCorrectionRecord again;
    again.index = 2;
    again.base = 1;
    directory.OnModelCorrection(again);  // rewrites the file from what it read, plus this one
  }
  std::string expected;
  {
    const std::string other = TempDir("model_corrections_file_new");
    MultiChannelCampaignDirectory directory(other, context_, controlled_, nullptr);
    directory.OnModelCorrection(rest);
    directory.OnModelCorrection(next);
    ModelCorrectionRecord again;
    again.index = 2;
    again.base = 1;
    directory.OnModelCorrection(again);
    expected = ReadText(other + "/model_corrections.csv");
  }
  EXPECT_EQ(ReadText(file), expected);
  // A row of the older width under the newer header is still refused.
  WriteText(file, written.substr(0, written.find('\n') + 1) + older.substr(older.find('\n') + 1));
  MultiChannelCampaignDirectory directory(dir_, context_, controlled_, nullptr);
  EXPECT_NE(MessageOf([&] { directory.ContinueFrom(resume_); }).find(": line 2 has not 9 fields"),
            std::string::npos);
}

// The progress lines of a nonlinear campaign (the fit, a refit, a model correction, an
// iteration) go to a stream the command shares (std::cerr): its precision is its own after each
// of them. Before, the lines set it to 4 digits and left it so for every later writer.
TEST_F(ModelCorrectionsFile, TheProgressLinesLeaveTheSharedStreamsPrecision) {
  std::ostringstream progress;
  const std::streamsize precision = progress.precision();
  MultiChannelCampaignDirectory directory(dir_, context_, controlled_, &progress);
  const auto unchanged = [&](const std::string& after) {
    EXPECT_EQ(progress.precision(), precision) << "after " << after;
    std::ostringstream expected;
    expected.precision(precision);
    expected << 1.23456789;
    const std::size_t at = progress.str().size();
    progress << 1.23456789 << "\n";
    EXPECT_EQ(progress.str().substr(at), expected.str() + "\n") << "after " << after;
  };
  directory.OnVehicleModelFit(SeededFit());
  unchanged("the fit's line");
  ModelCorrectionRecord record = SecondCorrection();
  record.refit = SeededFit();
  directory.OnModelCorrection(record);
  unchanged("a refit's and a correction's lines");
  correction::MultiChannelRecord iteration;
  iteration.index = 1;
  iteration.worst_percent = 0.98765432101234;
  iteration.metrics.rel_rms_error_percent = {0.98765432101234, 0.5};
  directory.OnIteration(iteration, Eigen::MatrixXd::Zero(4, 2), Eigen::MatrixXd::Zero(4, 2));
  unchanged("an iteration's line");
  // The lines themselves keep their 4 digits.
  EXPECT_NE(progress.str().find("(gain 0.5; 9 model runs, inner worst e_rel 0.7133 %)"),
            std::string::npos)
      << progress.str();
  EXPECT_NE(progress.str().find("(worst 0.9877 %)"), std::string::npos) << progress.str();
}

}  // namespace
}  // namespace rigloop::services
