// Acceptance of the campaign report (issue 14): the report of a converged default campaign is
// well-formed XML (a strict checker below: one root, balanced tags, quoted attributes, only the
// predefined and numeric entities), holds each figure once, its summary numbers equal
// summary.json's, it is under 2 MB; a failed and a refused campaign still get a report that says
// why; `rigloop report` rebuilds it, and says so when summary.json is missing.
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/io/json_reader.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace {

namespace fs = std::filesystem;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::ReadText;
using rigloop::testing::RunProcess;
using rigloop::testing::WriteText;

// "" when `xml` is well-formed, else what is wrong and where.
std::string WellFormedError(const std::string& xml) {
  std::vector<std::string> open;
  std::size_t i = 0;
  int roots = 0;
  auto at = [&](const std::string& what) { return what + " at offset " + std::to_string(i); };
  auto name_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' || c == '.';
  };
  auto check_text = [&](std::size_t begin, std::size_t end) -> std::string {
    for (std::size_t k = begin; k < end; ++k) {
      if (xml[k] == '<') return "'<' in text at offset " + std::to_string(k);
      if (xml[k] == '&') {
        const std::size_t semi = xml.find(';', k);
        if (semi == std::string::npos || semi > end) return "unterminated entity at " + std::to_string(k);
        const std::string entity = xml.substr(k + 1, semi - k - 1);
        static const std::regex allowed("amp|lt|gt|quot|apos|#[0-9]+|#x[0-9a-fA-F]+");
        if (!std::regex_match(entity, allowed)) return "entity &" + entity + "; not predefined";
      }
    }
    return "";
  };
  while (i < xml.size()) {
    const std::size_t lt = xml.find('<', i);
    const std::size_t text_end = lt == std::string::npos ? xml.size() : lt;
    if (open.empty()) {
      for (std::size_t k = i; k < text_end; ++k) {
        if (!std::isspace(static_cast<unsigned char>(xml[k]))) return "text outside the root at " + std::to_string(k);
      }
    } else if (std::string e = check_text(i, text_end); !e.empty()) {
      return e;
    }
    if (lt == std::string::npos) break;
    i = lt;
    if (xml.compare(i, 4, "<!--") == 0) {
      const std::size_t end = xml.find("-->", i);
      if (end == std::string::npos) return at("unterminated comment");
      i = end + 3;
    } else if (xml.compare(i, 2, "<?") == 0) {
      const std::size_t end = xml.find("?>", i);
      if (end == std::string::npos || !open.empty() || roots > 0) return at("misplaced processing instruction");
      i = end + 2;
    } else if (xml.compare(i, 9, "<!DOCTYPE") == 0) {
      const std::size_t end = xml.find('>', i);
      if (end == std::string::npos || !open.empty() || roots > 0) return at("misplaced DOCTYPE");
      i = end + 1;
    } else if (xml.compare(i, 2, "</") == 0) {
      std::size_t k = i + 2;
      while (k < xml.size() && name_char(xml[k])) ++k;
      const std::string name = xml.substr(i + 2, k - i - 2);
      while (k < xml.size() && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
      if (k >= xml.size() || xml[k] != '>') return at("bad end tag");
      if (open.empty() || open.back() != name) {
        return at("end tag </" + name + "> does not close <" + (open.empty() ? "" : open.back()) + ">");
      }
      open.pop_back();
      i = k + 1;
    } else {
      std::size_t k = i + 1;
      while (k < xml.size() && name_char(xml[k])) ++k;
      const std::string name = xml.substr(i + 1, k - i - 1);
      if (name.empty()) return at("empty tag name");
      std::vector<std::string> attributes;
      while (true) {
        while (k < xml.size() && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
        if (k >= xml.size()) return at("unterminated tag");
        if (xml[k] == '>' || xml.compare(k, 2, "/>") == 0) break;
        const std::size_t a = k;
        while (k < xml.size() && name_char(xml[k])) ++k;
        const std::string attribute = xml.substr(a, k - a);
        if (attribute.empty() || k >= xml.size() || xml[k] != '=') return at("bad attribute in <" + name + ">");
        for (const auto& seen : attributes) {
          if (seen == attribute) return at("duplicate attribute " + attribute);
        }
        attributes.push_back(attribute);
        ++k;
        if (k >= xml.size() || (xml[k] != '"' && xml[k] != '\'')) return at("unquoted attribute " + attribute);
        const std::size_t close = xml.find(xml[k], k + 1);
        if (close == std::string::npos) return at("unterminated attribute value");
        if (std::string e = check_text(k + 1, close); !e.empty()) return e;
        k = close + 1;
      }
      if (open.empty()) {
        if (++roots > 1) return at("second root element");
      }
      if (xml[k] == '>') {
        open.push_back(name);
        i = k + 1;
      } else {
        i = k + 2;
      }
    }
  }
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  return roots == 1 ? "" : "no root element";
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

const char* const kFigures[] = {"fig-summary", "fig-convergence", "fig-tracking", "fig-error",
                                "fig-psd",     "fig-bode",        "fig-limits",   "fig-fatigue"};

TEST(XmlCheck, RejectsWhatIsNotWellFormed) {
  EXPECT_EQ(WellFormedError("<a><b x=\"1\"/>t &amp; u</a>"), "");
  EXPECT_NE(WellFormedError("<a><b></a></b>"), "");
  EXPECT_NE(WellFormedError("<a x=1></a>"), "");
  EXPECT_NE(WellFormedError("<a>&nbsp;</a>"), "");
  EXPECT_NE(WellFormedError("<a>x < y</a>"), "");
  EXPECT_NE(WellFormedError("<a></a><b></b>"), "");
  EXPECT_NE(WellFormedError("<a x=\"1\" x=\"2\"></a>"), "");
  EXPECT_NE(WellFormedError("<a>"), "");
}

// The default campaign (60 s road reference, default settings) in process.
class ConvergedReport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(rigloop::testing::TempDir("report_converged") + "/run");
    fs::remove_all(*dir_);
    const auto run = RunProcess({RigloopExecutable(), "campaign", "--mode", "in-process", "--out", *dir_},
                                std::chrono::seconds(600));
    exit_code_ = run.exit_code;
    err_ = new std::string(run.err);
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete err_;
  }
  static std::string* dir_;
  static std::string* err_;
  static int exit_code_;
};
std::string* ConvergedReport::dir_ = nullptr;
std::string* ConvergedReport::err_ = nullptr;
int ConvergedReport::exit_code_ = -1;

TEST_F(ConvergedReport, IsWellFormedWithEveryFigureOnceAndUnder2MB) {
  ASSERT_EQ(exit_code_, 0) << *err_;
  const std::string html = ReadText(*dir_ + "/report.html");
  ASSERT_FALSE(html.empty()) << *err_;
  EXPECT_EQ(WellFormedError(html), "");
  for (const char* id : kFigures) {
    EXPECT_EQ(Count(html, std::string("<figure id=\"") + id + "\""), 1) << id;
  }
  EXPECT_EQ(Count(html, "<figure "), 8);
  EXPECT_EQ(Count(html, "<figcaption>"), 8);
  EXPECT_EQ(Count(html, "Not available"), 0);
  EXPECT_NE(html.find("Outcome: <b>converged</b>"), std::string::npos);
  // Self-contained: nothing fetched, no script.
  EXPECT_EQ(Count(html, "<script"), 0);
  EXPECT_EQ(Count(html, "href="), 0);
  EXPECT_EQ(Count(html, "src="), 0);
  EXPECT_LT(fs::file_size(*dir_ + "/report.html"), 2u * 1024 * 1024);
}

TEST_F(ConvergedReport, SummaryTableHoldsSummaryJsonsNumbers) {
  ASSERT_EQ(exit_code_, 0) << *err_;
  const std::string html = ReadText(*dir_ + "/report.html");
  const auto summary = rigloop::services::io::ParseJson(ReadText(*dir_ + "/summary.json"));
  EXPECT_EQ(summary.TextAt("schema"), "rigloop.campaign/2");
  std::map<std::string, double> table;
  const std::regex cell("data-key=\"([^\"]+)\" data-value=\"([^\"]+)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), cell); it != std::sregex_iterator(); ++it) {
    table[(*it)[1].str()] = std::stod((*it)[2].str());
  }
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); };
  for (const char* key : {"replays", "rollbacks", "final_rel_rms_error_percent", "final_peak_error",
                          "noise_floor_percent", "noise_floor_ratio", "wall_s"}) {
    ASSERT_TRUE(table.count(key)) << key;
    EXPECT_PRED2(near, table[key], summary.NumberAt(key)) << key;
  }
  EXPECT_PRED2(near, table["model.fit"], summary.Find("model")->NumberAt("fit"));
  // The simulated rig knows its transducer: the floor is there, with its source (issue 15).
  EXPECT_GT(summary.NumberAt("noise_floor_percent"), 0.0);
  EXPECT_NE(html.find("% (rig)"), std::string::npos);
  EXPECT_PRED2(near, table["iterations"], static_cast<double>(summary.Find("iterations")->items().size()));
  EXPECT_NE(html.find("data-key=\"status\">converged<"), std::string::npos);
  EXPECT_NE(html.find("data-key=\"model.spec\">" + summary.Find("model")->TextAt("spec") + "<"), std::string::npos);
  // The fatigue figure recomputes the ratios from the CSV files (17 digits): summary.json's
  // from the campaign's memory, within 1e-6.
  const auto& ratios = summary.Find("fatigue")->Find("damage_ratio")->items();
  ASSERT_EQ(ratios.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const std::string key = "fatigue.damage_ratio." + std::to_string(k);
    ASSERT_TRUE(table.count(key)) << key;
    EXPECT_NEAR(table[key], ratios[static_cast<std::size_t>(k)].Number(), 1e-6) << key;
    // A converged drive does the reference's damage within 5 %.
    EXPECT_NEAR(table[key], 1.0, 0.05) << key;
  }
}

TEST_F(ConvergedReport, ReportCommandRebuildsItAndSaysWhenSummaryIsMissing) {
  ASSERT_EQ(exit_code_, 0) << *err_;
  const std::string out = *dir_ + "/../again.html";
  const auto run = RunProcess({RigloopExecutable(), "report", *dir_, "--out", out});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(WellFormedError(ReadText(out)), "");
  // Without summary.json (a campaign that failed over a resumable directory): the iterations
  // come from session_state.txt and the report says the outcome is unknown and why.
  const std::string copy = *dir_ + "/../copy";
  fs::remove_all(copy);
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  fs::remove(copy + "/summary.json");
  fs::remove(copy + "/report.html");
  ASSERT_EQ(RunProcess({RigloopExecutable(), "report", copy}).exit_code, 0);
  const std::string html = ReadText(copy + "/report.html");
  EXPECT_EQ(WellFormedError(html), "");
  EXPECT_NE(html.find("Outcome: <b>unknown</b>"), std::string::npos);
  EXPECT_NE(html.find("no summary.json"), std::string::npos);
  EXPECT_EQ(Count(html, "<figure "), 8);
  EXPECT_EQ(RunProcess({RigloopExecutable(), "report", copy + "/nothing"}).exit_code, 2);
}

struct EndCase {
  std::string name, settings, expected_why;
  bool slow_rig = false;
  int exit_code = 0;
};

void PrintTo(const EndCase& c, std::ostream* os) { *os << c.name; }

class EndedReport : public ::testing::TestWithParam<EndCase> {};

TEST_P(EndedReport, SaysWhy) {
  const EndCase c = GetParam();
  const std::string dir = rigloop::testing::TempDir("report_" + c.name);
  const std::string reference = dir + "/reference_in.csv";
  ASSERT_EQ(RunProcess({RigloopExecutable(), "reference", "--kind", "road", "--duration", "6", "--rate",
                        "1024", "--seed", "1", "--out", reference}).exit_code, 0);
  std::vector<std::string> argv = {RigloopExecutable(), "campaign", "--mode", "in-process", "--config",
                                   WriteText(dir + "/settings.yaml", c.settings), "--reference",
                                   reference, "--out", dir + "/run"};
  if (c.slow_rig) {
    std::string text = ReadText(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
    const std::string key = "velocity_m_s: 2.0 ";
    ASSERT_NE(text.find(key), std::string::npos);
    text.replace(text.find(key), key.size(), "velocity_m_s: 0.9 ");
    argv.push_back("--rig");
    argv.push_back(WriteText(dir + "/slow_rig.yaml", text));
  }
  fs::remove_all(dir + "/run");
  const auto run = RunProcess(argv, std::chrono::seconds(300));
  ASSERT_EQ(run.exit_code, c.exit_code) << run.err;
  const std::string html = ReadText(dir + "/run/report.html");
  ASSERT_FALSE(html.empty()) << run.err;
  EXPECT_EQ(WellFormedError(html), "");
  EXPECT_NE(html.find("Outcome: <b>" + c.name + "</b>"), std::string::npos);
  EXPECT_NE(html.find(c.expected_why), std::string::npos) << html.substr(0, 3000);
  EXPECT_EQ(Count(html, "<figure "), 8);
}

INSTANTIATE_TEST_SUITE_P(
    Outcomes, EndedReport,
    ::testing::Values(
        // A delay of 8 samples where the rig has 1: no usable candidate (as in CampaignModes).
        EndCase{"failed",
                "candidates: [\"arx:2,2,8\"]\nidentification:\n  duration_s: 8\n"
                "correction:\n  tolerance_percent: 5\n  max_iterations: 3\n",
                "identification failed", false, 1},
        // A 0.9 m/s rig and a 35 % margin: u_1 would exceed the velocity limit (as in CampaignModes).
        EndCase{"refused",
                "candidates: [\"arx:4,3,1\"]\nidentification:\n  duration_s: 8\n  level_m: 0.0005\n"
                "correction:\n  tolerance_percent: 0\n  max_iterations: 3\n  stall_threshold: 0\n"
                "  safety:\n    policy: refuse\n    margin: 0.35\n",
                "velocity", true, 4}),
    [](const auto& info) { return info.param.name; });

}  // namespace
