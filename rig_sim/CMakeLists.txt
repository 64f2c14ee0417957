# rig_sim: the plants. Adds SUNDIALS (CVODE) to core.
# The single-actuator plants compiled as one source (rigloop_unity_source): half the CPU of one by
# one. The road simulators' sources stay on their own: grouped, they took as long (paired compiles
# in docs/performance.md, "Build"). The SUNDIALS kernels keep their own options below.
rigloop_unity_source(rig_sim_plants
  plant.cpp
  multi_channel_plant.cpp
  cvode_solver.cpp
  noise.cpp
  msp25_config.cpp
  gas_spring.cpp
  msp25_dynamics.cpp
  msp25_rig.cpp
  paper_plant.cpp
  transfer_function_plant.cpp)
rigloop_add_library(rigloop_rig_sim
  SOURCES
    ${rig_sim_plants}
    road_simulator_config.cpp
    road_simulator_dynamics.cpp
    road_simulator_rig.cpp
    sundials_dispatch.cpp
    sundials_kernels.cpp
  PUBLIC_DEPS rigloop_core
  PRIVATE_DEPS SUNDIALS::cvode)
# The SUNDIALS kernels run on vectors of 5-30 entries: the loop vectoriser's alignment prologue and
# remainder loops cost more there than they save; the straight-line (SLP) vectoriser pairs the
# elements of the fixed-length 5 and 7 loops without either: 2,680 M -> 2,633 M instructions of
# the 60 s `rigloop simulate` (docs/performance.md, "Issue 17, fourth pass"). Elementwise IEEE
# operations and no reassociation: the arithmetic is the same either way.
# GCC spells the two -fno-tree-loop-vectorize and -ftree-slp-vectorize; clang (the instrumented
# build, scripts/sanitize-build) refuses the first ("unknown argument") and spells them
# -fno-vectorize and -fslp-vectorize.
# (It is compiled without the precompiled header below, which was made with other options.)
set_source_files_properties(sundials_kernels.cpp PROPERTIES
                            COMPILE_OPTIONS
                              "$<IF:$<CXX_COMPILER_ID:GNU>,-fno-tree-loop-vectorize,-fno-vectorize>;$<IF:$<CXX_COMPILER_ID:GNU>,-ftree-slp-vectorize,-fslp-vectorize>"
                            SKIP_PRECOMPILE_HEADERS ON)
# Eigen and the standard headers come precompiled, made once for core (core/CMakeLists.txt).
target_precompile_headers(rigloop_rig_sim REUSE_FROM rigloop_core)
