#include "services/campaign/step_progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace rigloop::services {

bool IsTerminal(int fd) { return ::isatty(fd) == 1; }

StepProgress::StepProgress(std::ostream& out, bool live, std::chrono::milliseconds period)
    : out_(out), live_(live), period_(period) {
  if (live_) ticker_ = std::thread([this] { Tick(); });
}

StepProgress::~StepProgress() {
  End();
  if (ticker_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    ticker_.join();
  }
}

void StepProgress::Begin(const std::string& what, double expected_s) {
  End();
  std::lock_guard<std::mutex> lock(mutex_);
  what_ = what;
  expected_s_ = expected_s;
  started_ = std::chrono::steady_clock::now();
  active_ = true;
  if (live_) {
    Draw();
  } else {
    char about[48] = "";
    if (expected_s > 0) std::snprintf(about, sizeof about, ", about %.1f s", expected_s);
    out_ << "campaign: " << what << about << "\n" << std::flush;
  }
}

void StepProgress::End() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) return;
  active_ = false;
  if (live_) out_ << "\r\033[K" << std::flush;  // erase the line for the result that follows
}

void StepProgress::Draw() {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  char line[64];
  if (expected_s_ > 0) {
    std::snprintf(line, sizeof line, ": %.1f s of about %.1f s", elapsed, expected_s_);
  } else {
    std::snprintf(line, sizeof line, ": %.1f s", elapsed);
  }
  out_ << "\r\033[Kcampaign: " << what_ << line << std::flush;
}

void StepProgress::Tick() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!quit_) {
    wake_.wait_for(lock, period_);
    if (!quit_ && active_) Draw();
  }
}

}  // namespace rigloop::services
