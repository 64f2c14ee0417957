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
  PUBLIC_DEPS Eigen3::Eigen)
