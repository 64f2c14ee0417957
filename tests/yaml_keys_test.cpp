// The key rule shared by the rig and campaign config loaders (services/config/yaml_keys), on the
// inputs the fuzz targets found (fuzz/corpus/{rig,campaign}_config_fuzz/finding-*): every one is
// a one-line std::invalid_argument from both loaders, quickly.
#include "services/config/yaml_keys.hpp"

#include <chrono>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

std::string CorpusFile(const std::string& name) {
  std::ifstream in(testing::SourcePath("fuzz/corpus/" + name), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// The message of the std::invalid_argument `load` throws; "" if it does not throw.
template <typename Load>
std::string ErrorOf(Load load) {
  try {
    load();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::string RigError(const std::string& text) {
  return ErrorOf([&] { ParseRigConfig(text, "rig.yaml"); });
}
std::string CampaignError(const std::string& text) {
  return ErrorOf([&] { ParseCampaignSettings(text, "c.yaml"); });
}

// Keys that are maps or lists: yaml-cpp's BadConversion escaped both loaders (std::terminate in
// the fuzz target; exit 1 with a yaml-cpp message from the CLI instead of exit 2).
TEST(YamlKeys, KeyThatIsAMapOrListIsAOneLineError) {
  const std::string map_key = CorpusFile("rig_config_fuzz/finding-map-key");
  EXPECT_EQ(RigError(map_key), "rig.yaml: in 'limits': a key must be a plain name, not a map (line 2)");
  EXPECT_EQ(CampaignError(map_key), "c.yaml: in 'limits': a key must be a plain name, not a map (line 2)");
  const std::string list_key = CorpusFile("campaign_config_fuzz/finding-list-key");
  EXPECT_EQ(CampaignError(list_key), "c.yaml: a key must be a plain name, not a list (line 1)");
  EXPECT_EQ(RigError(list_key), "rig.yaml: a key must be a plain name, not a list (line 1)");
  EXPECT_EQ(RigError("? [a, b]\n: 1\n"), "rig.yaml: a key must be a plain name, not a list (line 1)");
}

// 'Billion laughs': 511 bytes of nested aliases are 10^9 nodes; the key check walked them all
// (the fuzz target timed out after 20 s). Refused at 100000 nodes, in well under a second.
TEST(YamlKeys, AliasExpansionIsRefusedQuickly) {
  for (const char* name : {"rig_config_fuzz/finding-alias-expansion",
                           "campaign_config_fuzz/finding-alias-expansion"}) {
    const std::string text = CorpusFile(name);
    ASSERT_FALSE(text.empty()) << name;
    const auto start = std::chrono::steady_clock::now();
    EXPECT_EQ(RigError(text), "rig.yaml: more than 100000 YAML nodes (aliases that expand?)");
    EXPECT_EQ(CampaignError(text), "c.yaml: more than 100000 YAML nodes (aliases that expand?)");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
  }
}

// An alias inside its own anchor's node (a1: &a1 [*a0, *a1]): yaml-cpp builds a cyclic node and
// the key check recursed until the stack overflowed (ASan, found by both YAML fuzz targets).
TEST(YamlKeys, AliasThatContainsItselfIsRefused) {
  for (const char* name : {"rig_config_fuzz/finding-recursive-alias",
                           "campaign_config_fuzz/finding-recursive-alias"}) {
    const std::string text = CorpusFile(name);
    ASSERT_FALSE(text.empty()) << name;
    EXPECT_NE(RigError(text).find("YAML nested more than 64 levels deep"), std::string::npos)
        << name << ": " << RigError(text);
    EXPECT_NE(CampaignError(text).find("YAML nested more than 64 levels deep"), std::string::npos)
        << name << ": " << CampaignError(text);
  }
  EXPECT_EQ(RigError("a: &a [*a]\n").rfind("rig.yaml: YAML nested more than 64 levels deep", 0), 0u)
      << RigError("a: &a [*a]\n");
}

TEST(YamlKeys, DuplicateKeysStillNameBothLines) {
  EXPECT_EQ(ErrorOf([] { RequireUniqueKeys(YAML::Load("a: 1\nb:\n  c: 1\n  c: 2\n")); }),
            "duplicate key 'b.c' (line 4; first on line 3)");
  EXPECT_EQ(ErrorOf([] { RequireUniqueKeys(YAML::Load("a: [1, {b: 1}]\n")); }), "");
}

// A bad value is named once: the parser's message names it, or ", got 'x'" does.
TEST(YamlKeys, ABadValueIsNamedOnce) {
  const std::string named = CampaignError("identification:\n  excitation: purple\n");
  EXPECT_EQ(named,
            "c.yaml: identification.excitation: unknown excitation 'purple' (expected "
            "uniform_noise, prbs or multisine) (line 2)");
  const std::string number = CampaignError("correction:\n  gain: fast\n");
  EXPECT_NE(number.find("correction.gain: "), std::string::npos) << number;
  EXPECT_NE(number.find("got 'fast' (line 2)"), std::string::npos) << number;
}

// A "when" setting names its own key, not the option it shares its values with.
TEST(YamlKeys, ASharedValueTypeNamesItsOwnKey) {
  EXPECT_EQ(CampaignError("correction:\n  learning:\n    frames: purple\n"),
            "c.yaml: correction.learning.frames: unknown value 'purple' (none | drifting | steady "
            "| always) "
            "(line 3)");
}

// Malformed YAML reads the same from every reader: the file, "malformed YAML", the line and
// column of the fault, then yaml-cpp's own words.
TEST(YamlKeys, MalformedYamlNamesTheLineAndColumnInEveryReader) {
  const std::string text = "a: 1\nb: [1, 2\n";
  const std::string alone = ErrorOf([&] { ParseYaml(text); });
  EXPECT_EQ(alone.rfind("malformed YAML (line 3, column 1): ", 0), 0u) << alone;
  EXPECT_EQ(RigError(text), "rig.yaml: " + alone);
  EXPECT_EQ(CampaignError(text), "c.yaml: " + alone);
  EXPECT_EQ(ErrorOf([] { ParseYaml("a: 1\n"); }), "");
}

}  // namespace
}  // namespace rigloop::services
