#include "tests/support/test_paths.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <vector>

namespace rigloop::testing {

std::string SourcePath(const std::string& relative) {
  return std::string(RIGLOOP_SOURCE_DIR) + "/" + relative;
}

std::string DataPath(const std::string& name) { return SourcePath("tests/data/" + name); }

std::string RigloopExecutable() { return std::string(RIGLOOP_BINARY_DIR) + "/services/rigloop"; }

namespace {

// Removes the test's directories when the test program exits, so a run leaves no files
// behind; RIGLOOP_KEEP_TEST_DIRS=1 keeps them for a post-mortem.
class TempDirs {
 public:
  ~TempDirs() {
    if (const char* keep = std::getenv("RIGLOOP_KEEP_TEST_DIRS"); keep && *keep && *keep != '0') {
      return;
    }
    std::error_code ignored;
    for (const auto& dir : dirs_) std::filesystem::remove_all(dir, ignored);
  }
  void Add(const std::filesystem::path& dir) { dirs_.push_back(dir); }

 private:
  std::vector<std::filesystem::path> dirs_;
};

TempDirs& Registry() {
  static TempDirs dirs;
  return dirs;
}

}  // namespace

std::string TempDir(const std::string& tag) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() /
                       ("rigloop_test_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  Registry().Add(dir);
  return dir.string();
}

}  // namespace rigloop::testing
