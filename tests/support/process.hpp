// Running the rigloop executable (or any program) from tests: one-shot runs with captured
// output, and long-lived children (nodes) that a test stops or kills.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace rigloop::testing {

struct ProcessResult {
  int exit_code = -1;  // -1 when killed by a signal or timed out
  bool timed_out = false;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs argv[0] with argv, waits at most `timeout`, captures stdout and stderr.
ProcessResult RunProcess(const std::vector<std::string>& argv,
                         std::chrono::seconds timeout = std::chrono::seconds(120));

// A child process with stdout/stderr redirected to files; killed (SIGKILL) on destruction if
// still running, and sent SIGTERM by the kernel when the thread that started it ends (the test
// program killed from outside leaves no child behind): start it on a thread that outlives it.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_prefix);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool Running();
  void Signal(int signal);
  // Waits for the exit; returns the exit code, or -1 on timeout or death by signal.
  int Wait(std::chrono::milliseconds timeout);
  std::string Stdout() const;
  std::string Stderr() const;

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  int status_ = 0;
  std::string out_path_, err_path_;
};

// The pid of a running process whose command line holds every one of `needles`, or -1.
pid_t FindProcess(const std::vector<std::string>& needles);

// Polls (every 20 ms) until `file` contains `text`; false if `timeout` passes first.
bool WaitForText(const std::string& file, const std::string& text, std::chrono::seconds timeout);

// Polls (every 20 ms) until `child`'s stderr contains `text`; false if the child exits or
// `timeout` passes first (the point at which a test signals a campaign, with no fixed sleep).
bool WaitForStderr(ChildProcess& child, const std::string& text, std::chrono::seconds timeout);

}  // namespace rigloop::testing
