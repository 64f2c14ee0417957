// Tests of correction/option_fields: VisitFields lists every CorrectionOptions field once, and
// the session state text carries each of them (the campaign settings reader's side is
// tests/campaign_config_test.cpp).
#include "correction/option_fields.hpp"

#include <set>
#include <string>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "tests/correction/option_samples.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::FieldTexts;
using rigloop::testing::NonDefaultCorrectionOptions;

TEST(OptionFields, EveryFieldHasOneDistinctName) {
  const auto fields = FieldTexts(CorrectionOptions{});
  std::set<std::string> names;
  for (const auto& [name, text] : fields) {
    EXPECT_TRUE(names.insert(name).second) << "listed twice: " << name;
  }
  // The 11 scalar fields, the 3 of safety, the 15 of learning, the 9 of nonlinear and the 10 of
  // change (the static_asserts count the struct members).
  EXPECT_EQ(fields.size(), 48u);
}

// The sample below is what the other tests rely on: a field left at its default would pass a
// round trip that forgot it.
TEST(OptionFields, SampleDiffersFromTheDefaultInEveryFieldAndIsValid) {
  const auto defaults = FieldTexts(CorrectionOptions{});
  const auto sample = FieldTexts(NonDefaultCorrectionOptions());
  ASSERT_EQ(sample.size(), defaults.size());
  for (std::size_t i = 0; i < sample.size(); ++i) {
    EXPECT_NE(sample[i].second, defaults[i].second) << sample[i].first;
  }
  std::string error;
  EXPECT_TRUE(NonDefaultCorrectionOptions().Validate(&error)) << error;
}

TEST(OptionFields, SessionStateTextCarriesEveryFieldInOrder) {
  SessionState state;
  state.options = NonDefaultCorrectionOptions();
  const std::string text = SerializeSessionState(state);
  std::size_t at = 0;
  for (const auto& [name, value] : FieldTexts(state.options)) {
    const std::string line = "\noptions." + name + " " + value + "\n";
    const std::size_t found = text.find(line, at);
    ASSERT_NE(found, std::string::npos) << "missing or out of order: " << line;
    at = found + 1;
  }
  EXPECT_EQ(FieldTexts(DeserializeSessionState(text).options), FieldTexts(state.options));
}

TEST(OptionFields, EnumFieldsParseByTheirToStringNames) {
  InitialDrive drive = InitialDrive::kInverse;
  FromString(ToString(InitialDrive::kReference), &drive);
  EXPECT_EQ(drive, InitialDrive::kReference);
  SafetyPolicy policy = SafetyPolicy::kScale;
  FromString(ToString(SafetyPolicy::kRefuse), &policy);
  EXPECT_EQ(policy, SafetyPolicy::kRefuse);
  EXPECT_THROW(FromString("sometimes", &policy), std::invalid_argument);
  LearningOrigin origin = LearningOrigin::kDrifting;
  FromString(ToString(LearningOrigin::kNone), &origin);
  EXPECT_EQ(origin, LearningOrigin::kNone);
  EXPECT_THROW(FromString("sometimes", &origin), std::invalid_argument);
}

}  // namespace
}  // namespace rigloop::correction
