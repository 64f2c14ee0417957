// Child processes of `rigloop campaign --mode processes`: the nodes of the process graph, each
// started from this executable with its own log file, watched, and stopped cleanly (SIGTERM,
// then SIGKILL after a grace period) when the campaign ends or the user presses Ctrl-C.
// A child that exits with code 2 refused its input (a bad option, a rig id already served):
// starting it again cannot help, so it is not restarted.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace rigloop::services {

struct ChildSpec {
  std::string name;               // "rig-sim", "identifier", "corrector"
  std::vector<std::string> argv;  // argv[0] is the program path
  std::string log_file;           // stdout and stderr go here (appended)
};

class Supervisor {
 public:
  static constexpr int kExitRefused = 2;  // rigloop's exit code for bad input
  Supervisor() = default;
  ~Supervisor();  // StopAll()
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Starts one child. @throws std::runtime_error naming the child if fork/exec fails.
  void Start(const ChildSpec& spec);
  // The first child that has exited (name, with its exit code or signal and the last line of
  // its log), or "" if all run.
  std::string FirstExited();
  // Starts again every child that exited, at most `max_restarts` times per child; returns one
  // line per restart ("rig-sim died of signal 9 (...); restarted, 1 of 3"). A child past its
  // limit, or one that exited with kExitRefused, stays down and FirstExited() reports it.
  std::vector<std::string> RestartExited(int max_restarts);
  // Sends SIGTERM to every running child, waits up to `grace` for them, then SIGKILLs the rest.
  void StopAll(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));
  // The path of this executable (/proc/self/exe), to start nodes from; in rigloop-all, the
  // rigloop beside it (services/cli/file_commands.hpp), as the one the user runs.
  static std::string SelfExecutable();

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = -1;
    bool exited = false;
    int status = 0;
    int restarts = 0;
  };
  bool Reap(Child& child);
  static pid_t Spawn(const ChildSpec& spec);
  static std::string Describe(const Child& child);
  std::vector<Child> children_;
};

}  // namespace rigloop::services
