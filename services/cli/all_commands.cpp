// The executable with all commands (services/rigloop_all_main.cpp) registers these; the order is
// the one `rigloop --help` lists. FileCommands() (services/cli/file_commands.cpp) is a part of it.
#include "services/cli/app.hpp"
#include "services/cli/commands.hpp"

namespace rigloop::services::cli {

std::span<const RegisterCommand> AllCommands() {
  static constexpr RegisterCommand kCommands[] = {
      RegisterDdsCommands,      RegisterNodeCommands,    RegisterCampaignCommand,
      RegisterIdentifyCommand,  RegisterSimulateCommand, RegisterReferenceCommand,
      RegisterConvertCommand,   RegisterReportCommand,   RegisterSecurityCommands};
  return kCommands;
}

}  // namespace rigloop::services::cli
