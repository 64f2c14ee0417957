// SIGINT/SIGTERM handling for nodes and long commands: the handler only sets a flag; run()
// loops poll StopRequested() and return cleanly.
#pragma once

namespace rigloop::services {

// Installs the SIGINT/SIGTERM handlers (idempotent).
void InstallStopHandlers();
// True once SIGINT or SIGTERM arrived, or RequestStop() was called.
bool StopRequested();
// Asks every run() loop of this process to stop (tests, composed nodes).
void RequestStop();
// Clears the flag (tests that run several nodes in sequence in one process).
void ResetStop();

}  // namespace rigloop::services
