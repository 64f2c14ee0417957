#include "services/io/csv.hpp"

#include <stdexcept>
#include <string>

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

}  // namespace
}  // namespace rigloop::services::io
