// rigloop-all: the executable with every command, the DDS nodes, campaigns, `dds` and
// `security` among them. `rigloop` hands it every command line it does not run itself
// (services/cli/file_commands.hpp); it can be run directly too. main stays thin.
#include "services/cli/app.hpp"
#include "services/memory_policy.hpp"

int main(int argc, char** argv) {
  rigloop::services::ConfigureMemoryForLargeRecords();
  return rigloop::services::cli::RunRigloop(argc, argv, rigloop::services::cli::AllCommands());
}
