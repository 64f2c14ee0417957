// Tests of services/config/campaign_config: the correction options are read by the one field
// list (correction::VisitFields), each under `correction.<name>`, with one-line errors naming
// the key for a value of the wrong kind or range.
#include "services/config/campaign_config.hpp"

#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "tests/correction/option_samples.hpp"

namespace rigloop::services {
namespace {

using rigloop::testing::FieldTexts;
using rigloop::testing::NonDefaultCorrectionOptions;

std::string CampaignError(const std::string& text) {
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
  correction::CorrectionOptions expected;
  expected.gain = 0.5;
  EXPECT_EQ(FieldTexts(settings.correction), FieldTexts(expected));
}

TEST(CampaignConfig, CorrectionOptionErrorsNameTheKey) {
  EXPECT_EQ(CampaignError("correction:\n  gian: 1\n"),
            "c.yaml: unknown campaign setting 'correction.gian' (line 2)");
  EXPECT_EQ(CampaignError("correction:\n  gain: fast\n"),
            "c.yaml: correction.gain: expected a number, got 'fast' (line 2)");
  EXPECT_EQ(CampaignError("correction:\n  max_iterations: 2.5\n"),
            "c.yaml: correction.max_iterations: expected an integer, got '2.5' (line 2)");
  // 2^32 + 1 used to wrap to 1 in the int.
  EXPECT_EQ(CampaignError("correction:\n  max_iterations: 4294967297\n"),
            "c.yaml: correction.max_iterations: out of range, got '4294967297' (line 2)");
  const std::string policy = CampaignError("correction:\n  safety:\n    policy: sometimes\n");
  EXPECT_NE(policy.find("correction.safety.policy: "), std::string::npos) << policy;
  EXPECT_NE(policy.find("got 'sometimes' (line 3)"), std::string::npos) << policy;
  // Ranges are CorrectionOptions::Validate's.
  EXPECT_NE(CampaignError("correction:\n  gain: 2.5\n").find("gain must lie in (0, 2)"),
            std::string::npos);
}

}  // namespace
}  // namespace rigloop::services
