// rigloop: the one executable. Everything lives in the services library; main stays thin.
#include "services/cli/app.hpp"
#include "services/memory_policy.hpp"

int main(int argc, char** argv) {
  rigloop::services::ConfigureMemoryForLargeRecords();
  return rigloop::services::cli::RunRigloop(argc, argv);
}
