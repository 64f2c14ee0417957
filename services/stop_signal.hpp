// SIGINT/SIGTERM handling for nodes and long commands: the handler only sets a flag; run()
// loops poll StopRequested() and return cleanly. A command with nothing to poll (a long fit in
// `rigloop identify`, a long replay in `rigloop simulate`) asks to exit at once instead.
#pragma once

#include <atomic>
#include <string>

namespace rigloop::services {

// The exit status of a command stopped by SIGINT/SIGTERM (128 + SIGINT, as shells report it).
inline constexpr int kExitStoppedBySignal = 130;

// From now on a stop signal ends the process at once with kExitStoppedBySignal, after removing
// the temporary file WriteFileAtomically is writing (so nothing half-written is left).
void ExitAtOnceOnStop();
// The temporary file being written, for ExitAtOnceOnStop's clean-up (services/io/atomic_file).
void SetPendingTempFile(const std::string& path);
void ClearPendingTempFile();

// Installs the SIGINT/SIGTERM handlers (idempotent).
void InstallStopHandlers();
// True once SIGINT or SIGTERM arrived, or RequestStop() was called.
bool StopRequested();
// The flag itself, for what polls it from inside a long computation (a campaign's in-process
// fits: core::ModelSelectionOptions::stop). Set exactly when StopRequested() is true.
const std::atomic<bool>* StopRequestFlag();
// Asks every run() loop of this process to stop (tests, composed nodes).
void RequestStop();
// Clears the flag (tests that run several nodes in sequence in one process).
void ResetStop();

}  // namespace rigloop::services
