// The rigloop command line: the root app, its global options and error handling.
#pragma once

namespace rigloop::services::cli {

// Parses argv, runs the chosen subcommand and returns the process exit code: 0 on success,
// 2 for a usage error or bad input, 1 for any other failure. Errors are one line on stderr.
int RunRigloop(int argc, char** argv);

}  // namespace rigloop::services::cli
