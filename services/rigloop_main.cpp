// rigloop: the one executable. Everything lives in the services library; main stays thin.
#include "services/cli/app.hpp"

int main(int argc, char** argv) { return rigloop::services::cli::RunRigloop(argc, argv); }
