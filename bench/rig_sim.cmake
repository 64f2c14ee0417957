# rig_sim: real-time factor of the MSP25 simulator on 60 s of road-like drive per rig config.
rigloop_add_benchmark(rig_sim_bench
  SOURCES rig_sim_bench.cpp
  DEPS rigloop_rig_sim rigloop_correction rigloop_services)
target_compile_definitions(rig_sim_bench PRIVATE RIGLOOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The integrator's error at the transducers per setting, against a far tighter reference (prints
# a table; not a timing).
add_executable(rig_sim_accuracy rig_sim_accuracy.cpp)
target_link_libraries(rig_sim_accuracy PRIVATE rigloop_rig_sim rigloop_correction rigloop_services)
rigloop_target_options(rig_sim_accuracy)
target_compile_definitions(rig_sim_accuracy PRIVATE RIGLOOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
