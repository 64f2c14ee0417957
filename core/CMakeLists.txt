# core: pure math. Links Eigen only: no DDS, no logging, no YAML, no SUNDIALS.
# Two groups of sources compiled as one each (rigloop_unity_source): the small sources, whose
# time is mostly parsing, and the least-squares sources, which share Eigen's QR and Cholesky code.
# The other sources stay on their own: grouped, they took as long or longer (the state-space and
# polynomial groups, paired compiles in docs/performance.md, "Build").
rigloop_unity_source(core_basics
  checksum.cpp
  rig_limits.cpp
  drive_check.cpp
  resample.cpp
  io_data.cpp
  fit_metrics.cpp
  estimation_result.cpp
  model_spec.cpp
  model_family.cpp
  model_selection.cpp
  polynomial_orders.cpp)
rigloop_unity_source(core_least_squares
  levenberg_marquardt.cpp
  block_least_squares.cpp
  arx.cpp)
rigloop_add_library(rigloop_core
  SOURCES
    ${core_basics}
    polynomial_filter.cpp
    polynomial_model.cpp
    polynomial_families.cpp
    static_nonlinearity.cpp
    ${core_least_squares}
    pem.cpp
    state_space_model.cpp
    state_space_riccati.cpp
    state_space_families.cpp
    state_space_subspace.cpp
    state_space_pem.cpp
    hammerstein_wiener.cpp
    eigen_instances.cpp
  PUBLIC_DEPS Eigen3::Eigen)
# Eigen and the standard headers most sources include, parsed once for core, correction and
# rig_sim (they reuse this header: the same options) instead of once per source. The code compiled
# is the same (docs/performance.md, "Build"); -DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON builds without.
# <core/eigen_instances.hpp> (through the include root, so that the list holds no path of the clone)
# declares the Eigen members that eigen_instances.cpp compiles once for all of them.
target_precompile_headers(rigloop_core PRIVATE
  <Eigen/Core> <Eigen/Cholesky> <Eigen/LU> <Eigen/QR> <Eigen/SVD> <Eigen/Eigenvalues>
  <core/eigen_instances.hpp>
  <algorithm> <cmath> <complex> <cstdint> <limits> <sstream> <stdexcept> <string> <string_view>
  <utility> <vector>)
