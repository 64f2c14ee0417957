// The rigloop command line: the root app, its global options and error handling.
#pragma once

#include <span>

namespace CLI {
class App;
}

namespace rigloop::services::cli {

struct CommandContext;

// Adds one subcommand (or a group) to the root app (services/cli/commands.hpp).
using RegisterCommand = void (*)(CLI::App& root, CommandContext& context);

// Parses argv with `commands` registered on the root app in that order, runs the chosen
// subcommand and returns the process exit code: 0 on success, 2 for a usage error or bad input, 1
// for any other failure. Errors are one line on stderr.
int RunRigloop(int argc, char** argv, std::span<const RegisterCommand> commands);

// Every subcommand, in the order `rigloop --help` lists them (services/cli/all_commands.cpp).
std::span<const RegisterCommand> AllCommands();

}  // namespace rigloop::services::cli
