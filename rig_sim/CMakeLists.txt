# rig_sim: the plants. Adds SUNDIALS (CVODE) to core.
rigloop_add_library(rigloop_rig_sim
  SOURCES
    plant.cpp
  PUBLIC_DEPS rigloop_core
  PRIVATE_DEPS SUNDIALS::cvode)
