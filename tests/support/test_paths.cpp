#include "tests/support/test_paths.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>

namespace rigloop::testing {

std::string SourcePath(const std::string& relative) {
  return std::string(RIGLOOP_SOURCE_DIR) + "/" + relative;
}

std::string DataPath(const std::string& name) { return SourcePath("tests/data/" + name); }

std::string RigloopExecutable() { return std::string(RIGLOOP_BINARY_DIR) + "/services/rigloop"; }

std::string TempDir(const std::string& tag) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() /
                       ("rigloop_test_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

}  // namespace rigloop::testing
