#include "services/supervisor.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace rigloop::services {

Supervisor::~Supervisor() { StopAll(); }

std::string Supervisor::SelfExecutable() {
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe");
  // rigloop-all starts its nodes through the rigloop beside it, which hands them back to it
  // (services/cli/file_commands.hpp): a node's command line is `.../rigloop node ...` whichever
  // of the two the user ran, as it was when there was one executable.
  if (self.filename() == "rigloop-all") {
    std::error_code error;
    const std::filesystem::path front = self.parent_path() / "rigloop";
    if (std::filesystem::exists(front, error)) return front.string();
  }
  return self.string();
}

void Supervisor::Start(const ChildSpec& spec) {
  children_.push_back(Child{spec, Spawn(spec), false, 0, 0});
}

pid_t Supervisor::Spawn(const ChildSpec& spec) {
  if (spec.argv.empty()) throw std::invalid_argument("child " + spec.name + " has no argv");
  const pid_t pid = ::fork();
  if (pid < 0) {
    throw std::runtime_error("cannot start " + spec.name + ": fork failed: " +
                             std::strerror(errno));
  }
  if (pid == 0) {
    // Child: own process group, so the terminal's Ctrl-C reaches only the supervisor, which
    // then stops the children in order.
    ::setpgid(0, 0);
    // If the supervisor dies without stopping us (SIGKILL), stop too: no orphan nodes.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    const int log = ::open(spec.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int in = ::open("/dev/null", O_RDONLY);
    if (log < 0 || in < 0) ::_exit(126);
    ::dup2(in, 0);
    ::dup2(log, 1);
    ::dup2(log, 2);
    std::vector<char*> args;
    for (const auto& a : spec.argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

bool Supervisor::Reap(Child& child) {
  if (child.exited) return true;
  if (::waitpid(child.pid, &child.status, WNOHANG) == child.pid) child.exited = true;
  return child.exited;
}

namespace {

// The last non-empty line of a child's log: usually why it stopped.
std::string LastLine(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

}  // namespace

std::string Supervisor::Describe(const Child& child) {
  if (WIFEXITED(child.status)) {
    const std::string last = LastLine(child.spec.log_file);
    return child.spec.name + " exited with code " + std::to_string(WEXITSTATUS(child.status)) +
           (last.empty() ? "" : ": " + last) + " (log: " + child.spec.log_file + ")";
  }
  return child.spec.name + " died of signal " + std::to_string(WTERMSIG(child.status)) +
         " (log: " + child.spec.log_file + ")";
}

std::string Supervisor::FirstExited() {
  for (auto& child : children_) {
    if (Reap(child)) return Describe(child);
  }
  return {};
}

std::vector<std::string> Supervisor::RestartExited(int max_restarts) {
  std::vector<std::string> lines;
  for (auto& child : children_) {
    if (!Reap(child) || child.restarts >= max_restarts) continue;
    if (WIFEXITED(child.status) && WEXITSTATUS(child.status) == kExitRefused) continue;
    const std::string what = Describe(child);
    child.pid = Spawn(child.spec);
    child.exited = false;
    child.status = 0;
    ++child.restarts;
    lines.push_back(what + "; restarted, " + std::to_string(child.restarts) + " of " +
                    std::to_string(max_restarts));
  }
  return lines;
}

void Supervisor::StopAll(std::chrono::milliseconds grace) {
  for (auto& child : children_) {
    if (!Reap(child)) ::kill(child.pid, SIGTERM);
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  for (auto& child : children_) {
    while (!Reap(child) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!Reap(child)) {
      ::kill(child.pid, SIGKILL);
      ::waitpid(child.pid, &child.status, 0);
      child.exited = true;
    }
  }
}

}  // namespace rigloop::services
