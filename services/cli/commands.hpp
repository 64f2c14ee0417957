// The rigloop subcommands. Each Register* function adds one subcommand (or a group) to the root
// app; its callback runs the command after parsing and stores the exit code in the context.
// Caller mistakes throw std::invalid_argument (exit 2); other failures std::runtime_error (exit 1).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace CLI {
class App;
class Validator;
}

namespace rigloop::services::cli {

struct CommandContext {
  int exit_code = 0;
};

void RegisterDdsCommands(CLI::App& root, CommandContext& context);
void RegisterNodeCommands(CLI::App& root, CommandContext& context);
void RegisterCampaignCommand(CLI::App& root, CommandContext& context);
void RegisterIdentifyCommand(CLI::App& root, CommandContext& context);
void RegisterSimulateCommand(CLI::App& root, CommandContext& context);
void RegisterReferenceCommand(CLI::App& root, CommandContext& context);
void RegisterConvertCommand(CLI::App& root, CommandContext& context);
void RegisterReportCommand(CLI::App& root, CommandContext& context);
void RegisterSecurityCommands(CLI::App& root, CommandContext& context);

// "a,b,,c" -> {"a", "b", "", "c"}: the comma-separated lists of options (--input, --channels).
std::vector<std::string> SplitCommaList(const std::string& text);

// The check of a --seed: a whole number from 0 to `max` (the largest its variable holds). CLI11
// alone takes "-1" and "99999999999999999999" for a std::uint64_t and wraps them to 2^64 - 1
// without a word.
CLI::Validator SeedValidator(std::uint64_t max = std::numeric_limits<std::uint64_t>::max());

}  // namespace rigloop::services::cli
