// The one copy of the Eigen members core/eigen_instances.hpp declares.
#include "core/eigen_instances.hpp"

RIGLOOP_EIGEN_MEMBERS();
