// Progress of a campaign's long steps (the identification run, the fit, each replay) on a
// stream. On a terminal one line rewrites itself while the step runs:
//   "campaign: replay of iteration 2 (60.0 s drive): 1.2 s of about 1.8 s"
// and is cleared when it ends (the step's own result line follows). Elsewhere (a log file, a
// pipe) each step is one line when it starts, with its expected duration when one is known:
//   "campaign: replay of iteration 2 (60.0 s drive), about 1.8 s"
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <ostream>
#include <string>
#include <thread>

namespace rigloop::services {

// True if file descriptor `fd` is a terminal (isatty).
bool IsTerminal(int fd);

class StepProgress {
 public:
  // `out` must outlive this object. `live`: rewrite one line (a terminal); else one line per step.
  StepProgress(std::ostream& out, bool live,
               std::chrono::milliseconds period = std::chrono::milliseconds(250));
  ~StepProgress();
  StepProgress(const StepProgress&) = delete;
  StepProgress& operator=(const StepProgress&) = delete;

  // Starts a step (ending one in progress). `expected_s` <= 0: the duration is not known.
  void Begin(const std::string& what, double expected_s);
  // Ends the step in progress, if any; on a terminal the line is cleared.
  void End();

 private:
  void Tick();
  void Draw();  // with mutex_ held

  std::ostream& out_;
  const bool live_;
  const std::chrono::milliseconds period_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread ticker_;
  bool quit_ = false;
  bool active_ = false;
  std::string what_;
  double expected_s_ = 0.0;
  std::chrono::steady_clock::time_point started_;
};

}  // namespace rigloop::services
