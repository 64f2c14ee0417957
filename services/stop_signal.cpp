#include "services/stop_signal.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstring>

namespace rigloop::services {
namespace {

std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_exit_at_once = 0;
// The temporary file being written (WriteFileAtomically), removed before an immediate exit.
char g_pending_temp[4096] = {};
volatile std::sig_atomic_t g_have_pending_temp = 0;

extern "C" void OnStopSignal(int) {
  g_stop.store(true);
  if (g_exit_at_once) {
    // Only async-signal-safe calls here.
    if (g_have_pending_temp) ::unlink(g_pending_temp);
    ::_exit(kExitStoppedBySignal);
  }
}

}  // namespace

void ExitAtOnceOnStop() {
  g_exit_at_once = 1;
  // A signal between InstallStopHandlers and here only set the flag: exit for it now.
  if (g_stop.load()) ::_exit(kExitStoppedBySignal);
}

void SetPendingTempFile(const std::string& path) {
  g_have_pending_temp = 0;
  if (path.size() >= sizeof g_pending_temp) return;  // too long to clean up: left as it is
  std::memcpy(g_pending_temp, path.c_str(), path.size() + 1);
  g_have_pending_temp = 1;
}

void ClearPendingTempFile() { g_have_pending_temp = 0; }

void InstallStopHandlers() {
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool StopRequested() { return g_stop.load(); }
const std::atomic<bool>* StopRequestFlag() { return &g_stop; }
void RequestStop() { g_stop.store(true); }
void ResetStop() { g_stop.store(false); }

}  // namespace rigloop::services
