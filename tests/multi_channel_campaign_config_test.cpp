// The settings of a multi-channel campaign from YAML (services/config/
// multi_channel_campaign_config): the defaults file equals the built-in defaults and lists every
// key, as the README and docs/correction.md do; unknown keys and wrong types are one line naming
// the key and its line; the rig-dependent defaults (every drive, each driven actuator's
// displacement) and the drive subset plant on the two-post road simulator.
#include "services/config/multi_channel_campaign_config.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/drive_subset_plant.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/support/yaml_keys.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::FlattenKeys;
using rigloop::testing::ReadText;
using rigloop::testing::SourcePath;

std::string ParseError(const std::string& text) {
  try {
    (void)ParseMultiChannelCampaignConfig(text, "m.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

rig_sim::RoadSimulatorRig TwoPost() {
  return rig_sim::RoadSimulatorRig(
      LoadRoadRigConfig(SourcePath("config/rigs/two_post_halfcar.yaml")));
}

TEST(MultiChannelCampaignConfig, EveryKeyIsInTheDefaultsTheReadmeAndTheCorrectionPage) {
  const std::string text = ReadText(SourcePath("config/campaigns/multi_axis_default.yaml"));
  std::set<std::string> in_file;
  FlattenKeys(YAML::Load(text), "", &in_file);
  const std::string readme = ReadText(SourcePath("README.md"));
  const std::string page = ReadText(SourcePath("docs/correction.md"));
  const std::vector<std::string> keys = MultiChannelCampaignSettingKeys();
  ASSERT_GE(keys.size(), 38u);  // 38 when this was written
  for (const std::string& key : keys) {
    EXPECT_TRUE(in_file.count(key)) << key << " is not in multi_axis_default.yaml";
    // docs/correction.md's table names each key in full, in backquotes; the README groups them
    // under their section, as for one channel: `identification.` `level_m`, `safety.margin`.
    EXPECT_NE(page.find("`" + key + "`"), std::string::npos) << key << " not in docs/correction.md";
    const std::size_t dot = key.find('.');
    const std::string leaf = dot == std::string::npos ? key : key.substr(dot + 1);
    EXPECT_NE(readme.find("`" + leaf + "`"), std::string::npos) << key << " not in the README";
  }
  for (const std::string& key : in_file) {
    EXPECT_NE(std::find(keys.begin(), keys.end(), key), keys.end()) << key << " is not read";
  }
}

TEST(MultiChannelCampaignConfig, TheDefaultsFileIsTheBuiltInDefaults) {
  const MultiChannelCampaignConfig file = ParseMultiChannelCampaignConfig(
      ReadText(SourcePath("config/campaigns/multi_axis_default.yaml")), "multi_axis_default.yaml");
  const MultiChannelCampaignSettings built_in;
  const MultiChannelCampaignSettings& s = file.settings;
  EXPECT_TRUE(file.drives.empty());
  EXPECT_TRUE(s.controlled.empty());
  EXPECT_EQ(s.method, built_in.method);
  EXPECT_EQ(s.orders, built_in.orders);
  EXPECT_EQ(s.weighting, built_in.weighting);
  EXPECT_EQ(s.coupling, built_in.coupling);
  EXPECT_EQ(s.noise_seed, built_in.noise_seed);
  EXPECT_EQ(s.excitation.kind, built_in.excitation.kind);
  // Exact: both are the same decimal literals parsed to the nearest double.
  EXPECT_EQ(s.excitation.duration_s, built_in.excitation.duration_s);
  EXPECT_EQ(s.excitation.level_m, built_in.excitation.level_m);
  EXPECT_EQ(s.excitation.level_kind, built_in.excitation.level_kind);
  EXPECT_EQ(s.excitation.band_low_hz, built_in.excitation.band_low_hz);
  EXPECT_EQ(s.excitation.band_high_hz, built_in.excitation.band_high_hz);
  EXPECT_EQ(s.excitation.transition_hz, built_in.excitation.transition_hz);
  EXPECT_EQ(s.excitation.taper_s, built_in.excitation.taper_s);
  EXPECT_EQ(s.excitation.seed, built_in.excitation.seed);
  EXPECT_EQ(s.inverse.band_low_hz, built_in.inverse.band_low_hz);
  EXPECT_EQ(s.inverse.band_high_hz, built_in.inverse.band_high_hz);
  EXPECT_EQ(s.inverse.transition_hz, built_in.inverse.transition_hz);
  EXPECT_EQ(s.inverse.regularisation, built_in.inverse.regularisation);
  EXPECT_EQ(s.inverse.q_high_hz, built_in.inverse.q_high_hz);
  EXPECT_EQ(s.inverse.q_transition_hz, built_in.inverse.q_transition_hz);
  EXPECT_EQ(s.inverse.pad_samples, built_in.inverse.pad_samples);
  EXPECT_EQ(s.welch.segment_length, built_in.welch.segment_length);
  EXPECT_EQ(s.welch.overlap, built_in.welch.overlap);
  EXPECT_EQ(s.coherence_threshold, built_in.coherence_threshold);
  const correction::MultiChannelOptions& c = s.correction;
  const correction::MultiChannelOptions& d = built_in.correction;
  EXPECT_EQ(c.gain, d.gain);
  EXPECT_EQ(c.tolerance_percent, d.tolerance_percent);
  EXPECT_EQ(c.stall_threshold, d.stall_threshold);
  EXPECT_EQ(c.max_iterations, d.max_iterations);
  EXPECT_EQ(c.max_consecutive_rollbacks, d.max_consecutive_rollbacks);
  EXPECT_EQ(c.gain_reduction, d.gain_reduction);
  EXPECT_EQ(c.initial_drive, d.initial_drive);
  EXPECT_EQ(c.initial_around_reference, d.initial_around_reference);
  EXPECT_EQ(c.evaluation_begin_s, d.evaluation_begin_s);
  EXPECT_EQ(c.evaluation_end_s, d.evaluation_end_s);
  EXPECT_EQ(c.safety.taper_s, d.safety.taper_s);
  EXPECT_EQ(c.safety.margin, d.safety.margin);
  EXPECT_EQ(c.safety.policy, d.safety.policy);
  EXPECT_EQ(c.learning.mode, d.learning.mode);
  EXPECT_EQ(c.learning.forgetting, d.learning.forgetting);
  EXPECT_EQ(c.learning.smoothing_bins, d.learning.smoothing_bins);
  EXPECT_EQ(c.learning.prior_std, d.learning.prior_std);
  EXPECT_EQ(c.learning.step_gain, d.learning.step_gain);
  EXPECT_EQ(c.learning.step_gain_low, d.learning.step_gain_low);
  EXPECT_EQ(c.learning.step_gain_low_hz, d.learning.step_gain_low_hz);
  EXPECT_EQ(c.learning.prior, d.learning.prior);
  EXPECT_EQ(c.learning.prior_std_min, d.learning.prior_std_min);
  EXPECT_EQ(c.learning.noise, d.learning.noise);
  EXPECT_EQ(c.learning.origin, d.learning.origin);
  EXPECT_EQ(c.learning.origin_step_gain, d.learning.origin_step_gain);
  EXPECT_EQ(c.learning.origin_error_limit_percent, d.learning.origin_error_limit_percent);
}

TEST(MultiChannelCampaignConfig, ReadsEveryKindOfValue) {
  const MultiChannelCampaignConfig c = ParseMultiChannelCampaignConfig(
      "method: ssest\ndrives: [rear.drive]\ncontrolled: [body.rear.acceleration]\n"
      "orders: [6, 0]\nweighting: cva\ncoupling: diagonal\nnoise_seed: 7\n"
      "identification:\n  duration_s: 12.5\n  seed: 3\n"
      "inverse:\n  pad_samples: 8192\n"
      "frf:\n  segment_length: 4096\n  coherence_threshold: 0.6\n"
      "correction:\n  initial_around_reference: true\n  safety:\n    policy: refuse\n"
      "  learning:\n    mode: broyden\n    smoothing_bins: 3\n    step_gain: 0.6\n"
      "    origin: always\n    origin_step_gain: 0.9\n    origin_error_limit_percent: 5\n"
      "    prior: measured\n    prior_std_min: 0.05\n",
      "m.yaml");
  EXPECT_EQ(c.settings.correction.learning.prior, correction::MatrixLearningPrior::kMeasured);
  EXPECT_DOUBLE_EQ(c.settings.correction.learning.prior_std_min, 0.05);
  const MultiChannelCampaignConfig residual = ParseMultiChannelCampaignConfig(
      "correction:\n  learning:\n    noise: residual\n",
      "m.yaml");
  EXPECT_EQ(c.settings.method, MultiChannelMethod::kPem);
  EXPECT_EQ(c.drives, (std::vector<std::string>{"rear.drive"}));
  EXPECT_EQ(c.settings.controlled, (std::vector<std::string>{"body.rear.acceleration"}));
  EXPECT_EQ(c.settings.orders, (std::vector<Eigen::Index>{6, 0}));
  EXPECT_EQ(c.settings.weighting, core::SubspaceWeighting::kCva);
  EXPECT_EQ(c.settings.coupling, correction::CouplingMode::kDiagonal);
  EXPECT_EQ(c.settings.noise_seed, 7u);
  EXPECT_DOUBLE_EQ(c.settings.excitation.duration_s, 12.5);
  EXPECT_EQ(c.settings.excitation.seed, 3u);
  EXPECT_EQ(c.settings.inverse.pad_samples, 8192);
  EXPECT_EQ(c.settings.welch.segment_length, 4096);
  EXPECT_DOUBLE_EQ(c.settings.coherence_threshold, 0.6);
  EXPECT_TRUE(c.settings.correction.initial_around_reference);
  EXPECT_EQ(c.settings.correction.safety.policy, correction::SafetyPolicy::kRefuse);
  EXPECT_EQ(c.settings.correction.learning.mode, correction::MatrixLearningMode::kBroyden);
  EXPECT_EQ(c.settings.correction.learning.smoothing_bins, 3);
  EXPECT_DOUBLE_EQ(c.settings.correction.learning.step_gain, 0.6);
  EXPECT_EQ(c.settings.correction.learning.origin, correction::MatrixLearningOrigin::kAlways);
  EXPECT_DOUBLE_EQ(c.settings.correction.learning.origin_step_gain, 0.9);
  EXPECT_DOUBLE_EQ(c.settings.correction.learning.origin_error_limit_percent, 5.0);
  EXPECT_EQ(residual.settings.correction.learning.noise, correction::MatrixLearningNoise::kResidual);
}

// correction.model nonlinear (services/campaign/vehicle_model.hpp): the keys read, the model
// file only named here (the front end reads it), and the refusals without a file or with a
// value out of range, naming the key and its line.
TEST(MultiChannelCampaignConfig, TheVehicleModelKeys) {
  const MultiChannelCampaignConfig c = ParseMultiChannelCampaignConfig(
      "correction:\n  model: nonlinear\n  vehicle_model:\n    file: lab.yaml\n"
      "    fit_linearisations: 4\n    fit_duration_s: 8.5\n    fit_threads: 2\n"
      "    inner_iterations: 5\n    refit: replays\n    refit_linearisations: 3\n",
      "m.yaml");
  const VehicleModelOptions& v = c.settings.vehicle_model;
  EXPECT_EQ(v.model, CorrectionModel::kNonlinear);
  EXPECT_EQ(v.file, "lab.yaml");
  EXPECT_FALSE(v.start.has_value());
  EXPECT_EQ(v.fit_linearisations, 4);
  EXPECT_DOUBLE_EQ(v.fit_duration_s, 8.5);
  EXPECT_EQ(v.fit_threads, 2);
  EXPECT_EQ(v.inner_iterations, 5);
  EXPECT_EQ(v.refit, VehicleRefit::kReplays);
  EXPECT_EQ(v.refit_linearisations, 3);
  EXPECT_EQ(ParseMultiChannelCampaignConfig("", "m.yaml").settings.vehicle_model.model,
            CorrectionModel::kLinear);
  EXPECT_EQ(ParseMultiChannelCampaignConfig("", "m.yaml").settings.vehicle_model.refit,
            VehicleRefit::kNone);
  EXPECT_EQ(ParseError("correction:\n  model: nonlinear\n"),
            "m.yaml: correction.vehicle_model.file: correction.model nonlinear needs the vehicle "
            "model (a road-simulator rig YAML)");
  EXPECT_NE(ParseError("correction:\n  model: quadratic\n")
                .find("unknown correction model 'quadratic' (expected linear or nonlinear)"),
            std::string::npos);
  EXPECT_NE(ParseError("correction:\n  model: nonlinear\n  vehicle_model:\n    file: a.yaml\n"
                       "    fit_threads: 0\n")
                .find("correction.vehicle_model.fit_threads must lie in [1, 64]"),
            std::string::npos);
  EXPECT_NE(ParseError("correction:\n  model: nonlinear\n  vehicle_model:\n    file: a.yaml\n"
                       "    inner_iterations: 0\n")
                .find("correction.vehicle_model.inner_iterations must be >= 1"),
            std::string::npos);
  EXPECT_NE(ParseError("correction:\n  model: nonlinear\n  vehicle_model:\n    file: a.yaml\n"
                       "    refit: always\n")
                .find("unknown vehicle model refit 'always' (expected none or replays)"),
            std::string::npos);
  EXPECT_NE(ParseError("correction:\n  model: nonlinear\n  vehicle_model:\n    file: a.yaml\n"
                       "    refit: replays\n    refit_linearisations: 0\n")
                .find("correction.vehicle_model.refit_linearisations must be >= 1"),
            std::string::npos);
}

TEST(MultiChannelCampaignConfig, BadKeysAndValuesAreOneLineNamingTheKeyAndLine) {
  EXPECT_EQ(ParseError("method: ss\ncandidates: [\"arx:1,1,1\"]\n"),
            "m.yaml: unknown multi-channel campaign setting 'candidates' (line 2; a road "
            "simulator's keys: config/campaigns/multi_axis_default.yaml)");
  EXPECT_EQ(ParseError("method: arx\n"),
            "m.yaml: method: unknown multi-channel method 'arx' (expected frf, ss or ssest) "
            "(line 1)");
  EXPECT_EQ(ParseError("orders: [8, -1]\n"),
            "m.yaml: orders: expected an order in [0, 200], got '-1' (line 1)");
  EXPECT_EQ(ParseError("noise_seed: -3\n"),
            "m.yaml: noise_seed: expected an integer >= 0, got '-3' (line 1)");
  EXPECT_EQ(ParseError("coupling: partial\n"),
            "m.yaml: coupling: unknown coupling mode 'partial' (expected full or diagonal) "
            "(line 1)");
  EXPECT_EQ(ParseError("controlled: body.front.acceleration\n"),
            "m.yaml: controlled: expected a list of channel names, got 'body.front.acceleration' "
            "(line 1)");
  EXPECT_EQ(ParseError("correction:\n  gain: 3\n"),
            "m.yaml: correction: gain must lie in (0, 2) (line 2)");
  EXPECT_NE(ParseError("correction:\n  learning:\n    mode: secant\n")
                .find("unknown learning mode 'secant' (none | broyden | least_squares)"),
            std::string::npos);
  EXPECT_EQ(ParseError("correction:\n  learning:\n    step_gain: 0\n"),
            "m.yaml: correction: learning.step_gain must lie in (0, 1] (line 3)");
  EXPECT_NE(ParseError("correction:\n  learning:\n    origin: drifting\n")
                .find("unknown learning origin 'drifting' (none | always | auto)"),
            std::string::npos);
  EXPECT_EQ(ParseError("method: ss\norders: []\n"),
            "m.yaml: orders: no state-space order given for method ss");
  EXPECT_EQ(ParseError("frf:\n  coherence_threshold: 1\n"),
            "m.yaml: frf.coherence_threshold must lie in (0, 1) (line 2)");
  EXPECT_NE(ParseError("noise_seed: 1\nnoise_seed: 2\n").find("duplicate key 'noise_seed'"),
            std::string::npos);
  // Values out of range name the key's line too, the rig-independent checks of the settings
  // and of the excitation included (they were met only with the rig, naming neither).
  EXPECT_EQ(ParseError("noise_seed: 1\nidentification:\n  corner_hz: 0\n"),
            "m.yaml: identification: corner_hz must be > 0 (line 3)");
  EXPECT_EQ(ParseError("identification:\n  low_band_hz: -2\n"),
            "m.yaml: low_band_hz must be >= 0 (line 2)");
  EXPECT_EQ(ParseError("identification:\n  low_band_hz: 5\n  low_band_decimation: 1\n"),
            "m.yaml: low_band_decimation must be >= 2 (line 3)");
  EXPECT_NE(ParseError("frf:\n  overlap: 1.5\n").find("(line 2)"), std::string::npos)
      << ParseError("frf:\n  overlap: 1.5\n");
  EXPECT_NE(ParseError("identification:\n  level_m: -1\n").find("level_m"), std::string::npos);
  EXPECT_NE(ParseError("identification:\n  level_m: -1\n").find("(line 2)"), std::string::npos)
      << ParseError("identification:\n  level_m: -1\n");
  // [] is the rig's default, and frf needs no orders.
  EXPECT_EQ(ParseError("method: frf\norders: []\ndrives: []\n"), "(no error)");
}

TEST(MultiChannelCampaignConfig, RigDefaultsAreEveryDriveAndTheirDisplacements) {
  rig_sim::RoadSimulatorRig rig = TwoPost();
  MultiChannelCampaignConfig all = ParseMultiChannelCampaignConfig("", "m.yaml");
  ResolveMultiChannelChannels(rig, &all);
  EXPECT_EQ(all.drives, (std::vector<std::string>{"front.drive", "rear.drive"}));
  EXPECT_EQ(all.settings.controlled,
            (std::vector<std::string>{"front.displacement", "rear.displacement"}));
  MultiChannelCampaignConfig rear = ParseMultiChannelCampaignConfig("drives: [rear.drive]\n", "m");
  ResolveMultiChannelChannels(rig, &rear);
  EXPECT_EQ(rear.settings.controlled, (std::vector<std::string>{"rear.displacement"}));
  MultiChannelCampaignConfig twice =
      ParseMultiChannelCampaignConfig("drives: [rear.drive, rear.drive]\n", "m");
  EXPECT_THROW(ResolveMultiChannelChannels(rig, &twice), std::invalid_argument);
}

// The drive channels not named are held at 0 in every replay: with the front actuator alone
// moving, the rear actuator's displacement stays at its rest (within its transducer's noise and
// the small motion the vehicle carries to it through the position loop's finite stiffness).
TEST(MultiChannelCampaignConfig, DriveSubsetPlantHoldsTheOtherActuatorsAtRest) {
  rig_sim::RoadSimulatorRig rig = TwoPost();
  DriveSubsetPlant front(rig, {"front.drive"});
  ASSERT_EQ(front.drive_channels().size(), 1u);
  EXPECT_EQ(front.drive_channels()[0].name, "front.drive");
  EXPECT_EQ(front.response_channels().size(), rig.response_channels().size());
  const double fs = rig.sample_rate_hz();
  const Eigen::Index n = static_cast<Eigen::Index>(3.0 * fs);
  Eigen::MatrixXd drive(n, 1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    drive(i, 0) = 0.005 * std::pow(std::sin(3.14159265358979 * t / 3.0), 2) *
                  std::sin(2 * 3.14159265358979 * 2.0 * t);
  }
  const Eigen::MatrixXd y = front.Play(drive, fs, {1}).samples;
  Eigen::Index front_col = -1, rear_col = -1;
  for (std::size_t i = 0; i < rig.response_channels().size(); ++i) {
    if (rig.response_channels()[i].name == "front.displacement")
      front_col = static_cast<Eigen::Index>(i);
    if (rig.response_channels()[i].name == "rear.displacement")
      rear_col = static_cast<Eigen::Index>(i);
  }
  ASSERT_GE(front_col, 0);
  ASSERT_GE(rear_col, 0);
  const double front_peak = y.col(front_col).cwiseAbs().maxCoeff();
  const double rear_peak = y.col(rear_col).cwiseAbs().maxCoeff();
  EXPECT_GT(front_peak, 0.003);             // the 5 mm drive moved the front actuator
  EXPECT_LT(rear_peak, 0.05 * front_peak);  // and the rear one stayed near its rest
  EXPECT_THROW(front.Play(Eigen::MatrixXd::Zero(n, 2), fs, {1}), std::invalid_argument);
  EXPECT_THROW(DriveSubsetPlant(rig, {"middle.drive"}), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::services
