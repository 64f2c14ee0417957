// services/io: atomic file writes and the JSON writer.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "services/io/atomic_file.hpp"
#include "services/io/json_writer.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::io {
namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(AtomicFile, WritesAndReplaces) {
  const std::string dir = rigloop::testing::TempDir("atomic_write");
  const std::string path = dir + "/out.txt";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(Slurp(path), "second");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir),
                          std::filesystem::directory_iterator{}),
            1);
}

TEST(AtomicFile, FailureLeavesTheOldFileAndNoTemporary) {
  const std::string dir = rigloop::testing::TempDir("atomic_fail");
  const std::string path = dir + "/out.txt";
  WriteFileAtomically(path, "kept");
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "half";
                                     throw std::runtime_error("writer failed");
                                   }),
               std::runtime_error);
  EXPECT_EQ(Slurp(path), "kept");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir),
                          std::filesystem::directory_iterator{}),
            1);
}

TEST(AtomicFile, MissingDirectoryIsAnError) {
  EXPECT_THROW(WriteFileAtomically("/nonexistent/dir/out.txt", "x"), std::runtime_error);
}

TEST(JsonWriter, CompactDocument) {
  std::ostringstream out;
  JsonWriter json(out, 0);
  Eigen::VectorXd v(3);
  v << 1.0, 0.5, std::nan("");
  json.BeginObject()
      .Field("schema", "x/1")
      .Field("n", 3)
      .Field("ok", true)
      .Field("v", v)
      .Key("names")
      .Value(std::vector<std::string>{"a", "b\"c"})
      .Key("empty")
      .BeginArray()
      .EndArray()
      .EndObject();
  EXPECT_EQ(out.str(),
            R"({"schema":"x/1","n":3,"ok":true,"v":[1,0.5,null],"names":["a","b\"c"],"empty":[]})");
}

TEST(JsonWriter, NumbersRoundTrip) {
  std::ostringstream out;
  JsonWriter json(out, 0);
  const double x = 0.1 + 0.2;
  json.BeginArray().Value(x).EndArray();
  const std::string text = out.str();
  EXPECT_EQ(std::stod(text.substr(1, text.size() - 2)), x);
}

TEST(JsonWriter, MatrixIsRowMajorNesting) {
  std::ostringstream out;
  JsonWriter json(out, 0);
  Eigen::MatrixXd m(2, 2);
  m << 1, 2, 3, 4;
  json.Matrix(m);
  EXPECT_EQ(out.str(), "[[1,2],[3,4]]");
}

}  // namespace
}  // namespace rigloop::services::io
