// Tests of services/config/campaign_config: the correction options are read by the one field
// list (correction::VisitFields), each under `correction.<name>`, with one-line errors naming
// the key for a value of the wrong kind or range.
#include "services/config/campaign_config.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "tests/correction/option_samples.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/support/yaml_keys.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::FieldTexts;
using rigloop::testing::NonDefaultCorrectionOptions;

std::string SettingsError(const std::string& text) {
  try {
    ParseCampaignSettings(text, "c.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// The YAML a person would write, nested (`safety:` a map of its own), built from the field list.
TEST(CampaignConfig, ReadsEveryCorrectionOptionByItsName) {
  const auto expected = FieldTexts(NonDefaultCorrectionOptions());
  YAML::Node root;
  for (const auto& [name, text] : expected) {
    const std::size_t dot = name.find('.');
    if (dot == std::string::npos) {
      root["correction"][name] = text;
    } else {
      root["correction"][name.substr(0, dot)][name.substr(dot + 1)] = text;
    }
  }
  YAML::Emitter out;
  out << root;
  const CampaignSettings settings = ParseCampaignSettings(out.c_str(), "c.yaml");
  EXPECT_EQ(FieldTexts(settings.correction), expected) << out.c_str();
}

TEST(CampaignConfig, UnsetCorrectionOptionsKeepTheirDefaults) {
  const CampaignSettings settings = ParseCampaignSettings("correction:\n  gain: 0.5\n", "c.yaml");
  // The campaign's defaults: the library's, but the nonlinear model's first correction on a road
  // and the change branch's corrections on a sweep.
  correction::CorrectionOptions expected = CampaignSettings{}.correction;
  EXPECT_EQ(expected.nonlinear.use, correction::LearningOrigin::kSteady);
  EXPECT_EQ(expected.nonlinear.corrections, 1);
  EXPECT_EQ(expected.change.use, correction::LearningOrigin::kDrifting);
  EXPECT_EQ(expected.change.corrections, 0);
  expected.gain = 0.5;
  EXPECT_EQ(FieldTexts(settings.correction), FieldTexts(expected));
}

TEST(CampaignConfig, CorrectionOptionErrorsNameTheKey) {
  EXPECT_EQ(SettingsError("correction:\n  gian: 1\n"),
            "c.yaml: unknown campaign setting 'correction.gian' (line 2)");
  EXPECT_EQ(SettingsError("correction:\n  gain: fast\n"),
            "c.yaml: correction.gain: expected a number, got 'fast' (line 2)");
  EXPECT_EQ(SettingsError("correction:\n  max_iterations: 2.5\n"),
            "c.yaml: correction.max_iterations: expected an integer, got '2.5' (line 2)");
  // 2^32 + 1 used to wrap to 1 in the int.
  EXPECT_EQ(SettingsError("correction:\n  max_iterations: 4294967297\n"),
            "c.yaml: correction.max_iterations: out of range, got '4294967297' (line 2)");
  const std::string policy = SettingsError("correction:\n  safety:\n    policy: sometimes\n");
  EXPECT_NE(policy.find("correction.safety.policy: "), std::string::npos) << policy;
  EXPECT_NE(policy.find("unknown drive safety policy 'sometimes' (expected scale, clip or "
                        "refuse) (line 3)"),
            std::string::npos)
      << policy;
  // Ranges are CorrectionOptions::Validate's.
  EXPECT_NE(SettingsError("correction:\n  gain: 2.5\n").find("gain must lie in (0, 2)"),
            std::string::npos);
}

// A value out of range named its key but not its line, unlike every other settings error (and
// the README's promise); now the key's line follows Validate()'s message, nested or top level.
TEST(CampaignConfig, AValueOutOfRangeNamesItsLine) {
  EXPECT_EQ(SettingsError("method: parametric\ncorrection:\n  tolerance_percent: -1\n"),
            "c.yaml: correction: tolerance_percent must be finite and >= 0 (line 3)");
  EXPECT_EQ(SettingsError("correction:\n  gain: 0.5\n  tolerance_percent: .nan\n"),
            "c.yaml: correction: tolerance_percent must be finite and >= 0 (line 3)");
  EXPECT_EQ(SettingsError("identification:\n  duration_s: 30\n  estimation_fraction: 2\n"),
            "c.yaml: estimation_fraction must lie in (0.1, 1) (line 3)");
  const std::string taper = SettingsError("correction:\n  safety:\n    taper_s: -1\n");
  EXPECT_NE(taper.find("(line 3)"), std::string::npos) << taper;
  // steady is a value of the shared enum (the nonlinear model's), not one the band takes.
  const std::string steady = SettingsError("inverse:\n  harmonics:\n    use: steady\n");
  EXPECT_NE(steady.find("inverse.harmonics.use must be none, drifting or always"),
            std::string::npos)
      << steady;
  EXPECT_EQ(SettingsError("inverse:\n  harmonics:\n    use: always\n"), "");
}

// update_model refits the model after every kept iteration, which discards the nonlinear
// model's fit: the two together would never play a correction from the nonlinear model.
TEST(CampaignConfig, UpdateModelAndTheNonlinearModelAreRefusedTogether) {
  const std::string both =
      SettingsError("update_model: true\ncorrection:\n  nonlinear:\n    use: always\n");
  EXPECT_NE(both.find("update_model: true cannot be combined with correction.nonlinear.use: "
                      "always"),
            std::string::npos)
      << both;
  EXPECT_EQ(SettingsError("update_model: true\n"), "");
  EXPECT_EQ(SettingsError("correction:\n  nonlinear:\n    use: always\n"), "");
}

// identification.duration_s: 0.5 (shorter than its two 1 s tapers) passed the settings and was
// refused by the campaign as "excitation options: taper_s must be ...", without the file.
TEST(CampaignConfig, AnExcitationThatCannotBeMadeNamesTheFile) {
  EXPECT_EQ(SettingsError("identification:\n  duration_s: 0.5\n"),
            "c.yaml: identification: taper_s must be >= 0 and shorter than half the duration");
  EXPECT_EQ(SettingsError("identification:\n  duration_s: 30\n  taper_s: -1\n"),
            "c.yaml: identification: taper_s must be >= 0 and shorter than half the duration "
            "(line 3)");
  EXPECT_EQ(SettingsError("identification:\n  level_m: 0\n"),
            "c.yaml: identification: level_m must be finite and > 0 (line 2)");
}

// Every key the reader takes is stated in the defaults file (with its default), in the README's
// settings list and in docs/correction.md's table (with its reason), so no setting the code has
// is hidden (issue 15, part 2: update_model was a field but not a key).
TEST(CampaignConfig, EveryKeyIsInTheDefaultsTheReadmeAndThisPage) {
  const std::string defaults_text = rigloop::testing::ReadText(
      rigloop::testing::SourcePath("config/campaigns/default.yaml"));
  std::set<std::string> defaults;
  rigloop::testing::FlattenKeys(YAML::Load(defaults_text), "", &defaults);
  const std::string readme = rigloop::testing::ReadText(rigloop::testing::SourcePath("README.md"));
  const std::string page =
      rigloop::testing::ReadText(rigloop::testing::SourcePath("docs/correction.md"));
  const std::vector<std::string> keys = CampaignSettingKeys();
  ASSERT_GE(keys.size(), 40u);  // 40 when this was written
  for (const std::string& key : keys) {
    EXPECT_TRUE(defaults.count(key)) << key << " is not in config/campaigns/default.yaml";
    // The README lists them grouped under their section: `identification.` `level_m`, ...
    const std::size_t dot = key.find('.');
    const std::string leaf = dot == std::string::npos ? key : key.substr(dot + 1);
    EXPECT_NE(readme.find("`" + leaf + "`"), std::string::npos) << key << " is not in the README";
    EXPECT_NE(page.find("`" + key + "`"), std::string::npos) << key << " is not in docs/correction.md";
  }
  // And the defaults file says nothing the reader does not take, and equals the built-in defaults.
  for (const std::string& key : defaults) {
    EXPECT_NE(std::find(keys.begin(), keys.end(), key), keys.end()) << key;
  }
  const CampaignSettings from_file = ParseCampaignSettings(defaults_text, "default.yaml");
  const CampaignSettings built_in;
  EXPECT_EQ(FieldTexts(from_file.correction), FieldTexts(built_in.correction));
  EXPECT_EQ(from_file.update_model, built_in.update_model);
  EXPECT_EQ(from_file.inverse.pad_samples, built_in.inverse.pad_samples);
  EXPECT_EQ(from_file.excitation.prbs_order, built_in.excitation.prbs_order);
}

TEST(CampaignConfig, ReadsTheModelUpdateAndThePrbsAndPaddingKeys) {
  const CampaignSettings s = ParseCampaignSettings(
      "update_model: true\nidentification:\n  excitation: prbs\n  prbs_order: 12\n"
      "  prbs_clock_divider: 3\ninverse:\n  pad_samples: 8192\n",
      "c.yaml");
  EXPECT_TRUE(s.update_model);
  EXPECT_EQ(s.excitation.prbs_order, 12);
  EXPECT_EQ(s.excitation.prbs_clock_divider, 3);
  EXPECT_EQ(s.inverse.pad_samples, 8192);
  EXPECT_EQ(SettingsError("update_model: sometimes\n"),
            "c.yaml: update_model: expected true or false, got 'sometimes' (line 1)");
}

}  // namespace
}  // namespace rigloop::services
