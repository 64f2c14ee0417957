# core: pure math. Links Eigen only: no DDS, no logging, no YAML, no SUNDIALS.
rigloop_add_library(rigloop_core
  SOURCES
    checksum.cpp
    rig_limits.cpp
    drive_check.cpp
    resample.cpp
    io_data.cpp
    fit_metrics.cpp
    polynomial_filter.cpp
    polynomial_model.cpp
    polynomial_orders.cpp
    estimation_result.cpp
    levenberg_marquardt.cpp
    block_least_squares.cpp
    arx.cpp
    pem.cpp
    state_space_model.cpp
    state_space_riccati.cpp
    state_space_subspace.cpp
    state_space_pem.cpp
    static_nonlinearity.cpp
    hammerstein_wiener.cpp
    model_spec.cpp
    model_family.cpp
    polynomial_families.cpp
    state_space_families.cpp
    model_selection.cpp
  PUBLIC_DEPS Eigen3::Eigen)
# Eigen and the standard headers most sources include, parsed once for core, correction and
# rig_sim (they reuse this header: the same options) instead of once per source. The code compiled
# is the same (docs/performance.md, "Build"); -DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON builds without.
target_precompile_headers(rigloop_core PRIVATE
  <Eigen/Core> <Eigen/Cholesky> <Eigen/LU> <Eigen/QR> <Eigen/SVD> <Eigen/Eigenvalues>
  <algorithm> <cmath> <complex> <cstdint> <limits> <sstream> <stdexcept> <string> <string_view>
  <utility> <vector>)
