#include "services/io/csv.hpp"

#include <cstdlib>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace rigloop::services::io {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseCsv(text, "f.csv");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(CsvTest, ParsesHeaderAndNumbers) {
  const CsvTable t = ParseCsv("t, \"u\" ,y\r\n0,1.5,-2e-3\r\n\n0.1,+2,3\n", "f.csv");
  ASSERT_EQ(t.columns.size(), 3u);
  EXPECT_EQ(t.columns[1], "u");
  EXPECT_EQ(t.rows(), 2);
  EXPECT_NEAR(t.values(0, 2), -2e-3, 1e-18);
  EXPECT_NEAR(t.Column("u")(1), 2.0, 0.0);
  EXPECT_TRUE(t.HasColumn("y"));
  EXPECT_EQ(t.ColumnIndex("y"), 2);
}

TEST(CsvTest, ErrorsNameFileLineAndColumn) {
  EXPECT_EQ(ErrorOf("u,y\n1,2\n1,abc\n"), "f.csv:3: column 'y': 'abc' is not a number");
  EXPECT_EQ(ErrorOf("u,y\n1,2\nnan,1\n"), "f.csv:3: column 'u': NaN is not allowed");
  EXPECT_EQ(ErrorOf("u,y\n1,inf\n"), "f.csv:2: column 'y': infinite value is not allowed");
  EXPECT_EQ(ErrorOf("u,y\n1,2\n1,2,3\n"), "f.csv:3: ragged row: expected 2 fields, found 3");
  EXPECT_EQ(ErrorOf("u,y\n1,\n"), "f.csv:2: column 'y': '' is not a number");
  // One sign only: '+' is skipped before from_chars, which must not then take a '-'.
  EXPECT_EQ(ErrorOf("u,y\n1,+-1\n"), "f.csv:2: column 'y': '+-1' is not a number");
  EXPECT_EQ(ErrorOf("u,y\n++1,2\n"), "f.csv:2: column 'u': '++1' is not a number");
  EXPECT_EQ(ErrorOf("u,y\n-+1,2\n"), "f.csv:2: column 'u': '-+1' is not a number");
  EXPECT_EQ(ErrorOf("u,y\n+,2\n"), "f.csv:2: column 'u': '+' is not a number");
  EXPECT_EQ(ErrorOf("u,y\n"), "f.csv: no data rows after the header");
  EXPECT_EQ(ErrorOf(""), "f.csv: empty file (no header row)");
  EXPECT_EQ(ErrorOf("u,u\n1,2\n"), "f.csv:1: duplicate column 'u'");
  EXPECT_EQ(ErrorOf("u,,y\n1,2,3\n"), "f.csv:1: empty column name in header");
  const CsvTable t = ParseCsv("u,y\n1,2\n", "f.csv");
  try {
    t.ColumnIndex("x");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "f.csv: no column 'x' (columns: u, y)");
  }
  EXPECT_THROW(ReadCsv("/nonexistent/file.csv"), std::invalid_argument);
}

// ParseCsv's outcome must be ParseCsvByLines's: the same message, or the same columns and the
// same values bit for bit.
std::string Outcome(CsvTable (*parse)(std::string_view, const std::string&), std::string_view text) {
  try {
    const CsvTable t = parse(text, "f.csv");
    std::string out = std::to_string(t.rows()) + "x" + std::to_string(t.columns.size()) + ":";
    for (const std::string& c : t.columns) out += c + "|";
    std::vector<char> bits(static_cast<std::size_t>(t.values.size()) * sizeof(double));
    if (!bits.empty()) std::memcpy(bits.data(), t.values.data(), bits.size());
    return out + std::string(bits.begin(), bits.end());
  } catch (const std::invalid_argument& e) {
    return std::string("error: ") + e.what();
  }
}

void ExpectSameOutcome(std::string_view text) {
  EXPECT_EQ(Outcome(ParseCsv, text), Outcome(ParseCsvByLines, text)) << "text: '" << text << "'";
}

TEST(CsvTest, OnePassAgreesWithTheLineByLineDefinitionOnTheEdges) {
  for (const char* text :
       {"u,y\n1,2", "u,y\n1,2\n", "u,y\r\n1,2\r\n", "u,y\n\n\n1,2\n\n", "\n \t\r\nu,y\n1,2\n",
        "u,y\n 1 ,\t2\t\r\n", "u,y\n+1,+-2\n", "u,y\n++1,2\n", "u,y\n1e-400,2\n",
        "u,y\n1e400,2\n", "u,y\n4.9e-324,2\n", "u,y\n1\r,2\n", "u,y\n\r1,2\n", "u,y\n1,2\r3\n",
        "u,y\n1 2,3\n", "u,y\nnan(1),2\n", "u,y\nabc,1,2\n", "u,y\n1,\n", "u,y\n,\n", "u\n1\n\n\n",
        "u\n1", "u\n-", "u,y\n1,2,\n", "u,y\n1,2\n3\n", "u,y\n0x10,1\n", "u,y\n.5,5.\n",
        "u,y\n1e5,1E+5\n", "u,y\n-0,0\n", "u,y\n1,2\n \n3,4", "u,y\n1,inf\n", "u,y\n1,-infinity\n",
        "t,u,y\n0.0000000000,-1.5858438431,0.142083860815\n0.0010000000,0.301579168229,-1.43862685708\n"}) {
    ExpectSameOutcome(text);
  }
}

// Random texts over the characters and tokens that matter (digits, signs, exponents, spaces,
// tabs, CR, LF, commas, nan/inf, out-of-range exponents), seeded: 20000 texts, each compared.
TEST(CsvTest, OnePassAgreesWithTheLineByLineDefinitionOnRandomTexts) {
  const std::vector<std::string> tokens = {"0", "1", "7", "9", ".", "-", "+", "e", "E", ",", ",",
                                           "\n", "\n", "\r\n", " ", "\t", "\r", "nan", "inf",
                                           "e400", "e-400", "1.25", "x", "\"", "\n\n"};
  std::mt19937 rng(17);
  std::uniform_int_distribution<std::size_t> pick(0, tokens.size() - 1);
  std::uniform_int_distribution<int> length(0, 40);
  const std::vector<std::string> headers = {"u,y\n", "t,u,y\n", "u\n", " a , \"b\"\r\n", ""};
  std::uniform_int_distribution<std::size_t> header(0, headers.size() - 1);
  for (int k = 0; k < 20000; ++k) {
    std::string text = headers[header(rng)];
    for (int n = length(rng); n > 0; --n) text += tokens[pick(rng)];
    ExpectSameOutcome(text);
    if (::testing::Test::HasFailure()) return;
  }
}

// Numbers of every shape the one-pass reading converts itself (up to 19 digits, exponents up to
// +-22 and beyond, 2^53 and its neighbours) and just outside it, each compared bit for bit with
// the definition (std::from_chars): 200 tables of 500 seeded random numbers.
TEST(CsvTest, OnePassNumbersAreFromCharsNumbersBitForBit) {
  std::mt19937 rng(53);
  std::uniform_int_distribution<int> count(1, 22), digit(0, 9), coin(0, 1), exponent(-30, 30);
  for (int table = 0; table < 200; ++table) {
    std::string text = "x\n9007199254740992\n9007199254740993\n-0\n0.0010000000\n";
    for (int row = 0; row < 500; ++row) {
      std::string number = coin(rng) ? "-" : "";
      const int digits = count(rng);
      const int point = std::uniform_int_distribution<int>(0, digits)(rng);
      for (int k = 0; k < digits; ++k) {
        if (k == point && coin(rng)) number += '.';
        number += static_cast<char>('0' + digit(rng));
      }
      if (coin(rng)) {
        const int e = exponent(rng);
        // Appended piece by piece (GCC 12 warned falsely on one string sum here).
        number += coin(rng) ? 'e' : 'E';
        if (e < 0) {
          number += '-';
        } else if (coin(rng)) {
          number += '+';
        }
        if (coin(rng)) number += '0';
        number += std::to_string(std::abs(e));
      }
      text += number + "\n";
    }
    ExpectSameOutcome(text);
    // Every number is valid: the table must parse (else the comparison proved nothing).
    EXPECT_EQ(ParseCsv(text, "f.csv").rows(), 504);
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace
}  // namespace rigloop::services::io
