// Every test program runs in a DDS partition of its own (docs/process_graph.md, "Partitions"):
// before main, unless RIGLOOP_DDS_PARTITION is already set, it is set to
// rigloop-test-<pid>-<random>. Participants created in the program and every child process
// (which inherits the environment) take it, so two test runs on one machine, in two worktrees
// or CI beside a developer, never match each other's endpoints on the same domain id. Linked
// into every test program as an object (not from a static library, where an unreferenced
// object would be left out).
#include <unistd.h>

#include <cstdlib>
#include <random>
#include <string>

namespace {

struct RunPartition {
  RunPartition() {
    if (const char* set = std::getenv("RIGLOOP_DDS_PARTITION"); set != nullptr) return;
    std::random_device entropy;
    const std::string name = "rigloop-test-" + std::to_string(::getpid()) + "-" +
                             std::to_string(entropy() % 1000000000u);
    ::setenv("RIGLOOP_DDS_PARTITION", name.c_str(), 0);
  }
};

const RunPartition kRunPartition;

}  // namespace
