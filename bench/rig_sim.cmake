# rig_sim: real-time factor of the MSP25 simulator on 60 s of road-like drive per rig config.
rigloop_add_benchmark(rig_sim_bench
  SOURCES rig_sim_bench.cpp
  DEPS rigloop_rig_sim rigloop_correction rigloop_services)
target_compile_definitions(rig_sim_bench PRIVATE RIGLOOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
