// services/io: atomic file writes, whole-file reads and the JSON writer.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <thread>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"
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

// Every byte, for an empty file, a small one and one of 9 MiB (buffer advised for huge pages),
// with NUL bytes and no final newline; a pipe read to its end; errors as one line.
TEST(FileBytes, ReadsTheWholeFileExactly) {
  const std::string dir = rigloop::testing::TempDir("file_bytes");
  std::mt19937 rng(7);
  std::string big(9u << 20, '\0');
  for (char& c : big) c = static_cast<char>(rng());
  for (const std::string& content : {std::string(), std::string("t,u\n0,1"), big}) {
    const std::string path = rigloop::testing::WriteText(dir + "/f.bin", content);
    const FileBytes bytes = ReadFileBytes(path);
    ASSERT_EQ(bytes.size(), content.size());
    EXPECT_TRUE(bytes.view() == content);
  }
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  // More than the reader's first buffer (64 KiB) and the pipe's: written by a thread meanwhile.
  const std::string piped(300000, 'x');
  std::thread writer([&] {
    for (std::size_t done = 0; done < piped.size();) {
      const ssize_t n = ::write(fds[1], piped.data() + done, std::min<std::size_t>(7000, piped.size() - done));
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::close(fds[1]);
  });
  const FileBytes from_pipe = ReadFileBytes("/proc/self/fd/" + std::to_string(fds[0]));
  writer.join();
  ::close(fds[0]);
  EXPECT_TRUE(from_pipe.view() == piped);
  for (const std::string& bad : {dir + "/missing.csv", dir}) {
    try {
      ReadFileBytes(bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "cannot read '" + bad + "'");
    }
  }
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
