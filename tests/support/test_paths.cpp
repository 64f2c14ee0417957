#include "tests/support/test_paths.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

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

namespace {

// The contents of a /proc file, "" if it cannot be read. Not an ifstream: a process that exits
// between the directory listing and the read makes read(2) fail with ESRCH, and libstdc++'s
// filebuf throws on a read error (seen in a sanitized run on a loaded machine).
std::string ReadProcFile(const std::filesystem::path& path) {
  std::string text;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return text;
  char buffer[4096];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got <= 0) break;  // end, or the process is gone: what was read is all there is
    text.append(buffer, static_cast<std::size_t>(got));
  }
  ::close(fd);
  return text;
}

// The live (not zombie) children of this process, as "pid: command line".
std::vector<std::pair<pid_t, std::string>> LiveChildren() {
  std::vector<std::pair<pid_t, std::string>> children;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string text = ReadProcFile(entry.path() / "stat");
    const auto paren = text.rfind(')');  // the command name may hold spaces and parentheses
    if (paren == std::string::npos) continue;
    std::istringstream fields(text.substr(paren + 1));
    char state = 0;
    long ppid = 0;
    fields >> state >> ppid;
    if (ppid != ::getpid() || state == 'Z') continue;
    std::string command = ReadProcFile(entry.path() / "cmdline");
    for (char& c : command) c = c == '\0' ? ' ' : c;
    children.emplace_back(static_cast<pid_t>(std::stol(name)), command);
  }
  return children;
}

// Every test program that uses these helpers checks at its end that it leaves no process
// behind: a child still running 10 s after the last test is a failure naming it, and is killed.
class NoProcessLeftBehind final : public ::testing::Environment {
 public:
  void TearDown() override {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!LiveChildren().empty() && std::chrono::steady_clock::now() < deadline) {
      while (::waitpid(-1, nullptr, WNOHANG) > 0) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    for (const auto& [pid, command] : LiveChildren()) {
      ADD_FAILURE() << "the test program left process " << pid << " running: " << command;
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

[[maybe_unused]] ::testing::Environment* const kNoProcessLeftBehind =
    ::testing::AddGlobalTestEnvironment(new NoProcessLeftBehind);

}  // namespace

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace rigloop::testing
