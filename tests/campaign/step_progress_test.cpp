// StepProgress (services/campaign/step_progress): one line per step where stderr is not a
// terminal, a self-rewriting line cleared at the end where it is.
#include "services/campaign/step_progress.hpp"

#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace rigloop::services {
namespace {

TEST(StepProgress, OneLinePerStepWithItsExpectedTimeWhenNotATerminal) {
  std::ostringstream out;
  {
    StepProgress steps(out, /*live=*/false);
    steps.Begin("identification run (30.0 s drive)", 0.0);
    steps.End();
    steps.Begin("replay of iteration 1 (60.0 s drive)", 1.25);
    steps.Begin("replay of iteration 2 (60.0 s drive)", 1.3);  // ends the one before
  }
  EXPECT_EQ(out.str(),
            "campaign: identification run (30.0 s drive)\n"
            "campaign: replay of iteration 1 (60.0 s drive), about 1.2 s\n"
            "campaign: replay of iteration 2 (60.0 s drive), about 1.3 s\n");
}

TEST(StepProgress, ALiveLineShowsElapsedAndExpectedAndIsClearedAtTheEnd) {
  std::ostringstream out;
  {
    StepProgress steps(out, /*live=*/true, std::chrono::milliseconds(5));
    steps.Begin("fitting 6 candidates on 30720 samples", 3.1);
    steps.End();
    steps.End();  // nothing in progress: nothing written
  }
  const std::string text = out.str();
  EXPECT_EQ(text.rfind("\r\033[Kcampaign: fitting 6 candidates on 30720 samples: 0.", 0), 0u)
      << text;
  EXPECT_NE(text.find(" s of about 3.1 s"), std::string::npos) << text;
  const std::string clear = "\r\033[K";
  ASSERT_GE(text.size(), clear.size());
  EXPECT_EQ(text.substr(text.size() - clear.size()), clear) << "the line is cleared at the end";
  EXPECT_EQ(text.find('\n'), std::string::npos) << "a live line never scrolls";
}

}  // namespace
}  // namespace rigloop::services
