// The commands the rigloop executable runs itself, and the hand-over of every other command line
// to the executable with all commands. `rigloop` links neither Fast DDS nor OpenSSL, so that a
// file-to-file command (simulate, identify, reference, convert, report) does not pay the dynamic
// loader's work for them at every start (about 20 ms of CPU: docs/performance.md, "Issue 17,
// fifth pass"). Every other command line (the nodes, campaigns, dds, security, --help,
// --version, a usage error) is handed unchanged to rigloop-all beside it, by exec: the
// same process id, arguments, environment and descriptors, parsed by the same code as before.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <system_error>

#include "services/cli/app.hpp"

namespace rigloop::services::cli {

// The file-to-file commands, in the order of AllCommands().
std::span<const RegisterCommand> FileCommands();

// The names of the root app's subcommands with AllCommands(), in that order.
std::span<const std::string_view> AllCommandNames();

// Whether argv names a command of FileCommands(): argv[1..] is zero or more `--log-level V` or
// `--log-level=V` (V neither an option nor a subcommand's name, which the root app would not take
// as the level's value) and then that command's name. For such a command line the root app with
// FileCommands() parses exactly as the one with AllCommands(): what follows the command's name is
// the command's, and the root app's own options are the same.
bool IsFileCommandLine(int argc, char** argv);

// rigloop-all in the folder of this process's executable (/proc/self/exe); "" with `error` set
// if that link cannot be read (no /proc).
std::string AllCommandsExecutable(std::error_code& error);

// Replaces this process by AllCommandsExecutable() with the same argv. Returns only if that
// fails, after one line on stderr, with exit code 1: the executable is missing, its folder is
// unknown without /proc, or it cannot be run (an incomplete installation, not bad input).
int RunWithAllCommands(char** argv);

}  // namespace rigloop::services::cli
