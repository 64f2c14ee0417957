# rig_sim: the plants. Adds SUNDIALS (CVODE) to core.
rigloop_add_library(rigloop_rig_sim
  SOURCES
    plant.cpp
    multi_channel_plant.cpp
    cvode_solver.cpp
    sundials_kernels.cpp
    noise.cpp
    msp25_config.cpp
    msp25_dynamics.cpp
    msp25_rig.cpp
    road_simulator_config.cpp
    road_simulator_dynamics.cpp
    road_simulator_rig.cpp
    paper_plant.cpp
    transfer_function_plant.cpp
  PUBLIC_DEPS rigloop_core
  PRIVATE_DEPS SUNDIALS::cvode)
