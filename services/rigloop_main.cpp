// rigloop: the executable users run. It runs the file-to-file commands itself and hands every
// other command line to rigloop-all (services/cli/file_commands.hpp); main stays thin.
#include "services/cli/app.hpp"
#include "services/cli/file_commands.hpp"
#include "services/memory_policy.hpp"

int main(int argc, char** argv) {
  namespace cli = rigloop::services::cli;
  if (!cli::IsFileCommandLine(argc, argv)) return cli::RunWithAllCommands(argv);
  rigloop::services::ConfigureMemoryForLargeRecords();
  return cli::RunRigloop(argc, argv, cli::FileCommands());
}
