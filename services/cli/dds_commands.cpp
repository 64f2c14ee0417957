#include "services/cli/commands.hpp"
namespace rigloop::services::cli { void RegisterDdsCommands(CLI::App&, CommandContext&) {} }
