# core: pure math. Links Eigen only: no DDS, no logging, no YAML, no SUNDIALS.
rigloop_add_library(rigloop_core
  SOURCES
    checksum.cpp
    rig_limits.cpp
    io_data.cpp
    fit_metrics.cpp
  PUBLIC_DEPS Eigen3::Eigen)
