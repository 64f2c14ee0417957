# rig_sim: the plants against analytic figures (docs/rig_sim.md), the rig-config loader and
# `rigloop simulate`.
rigloop_add_unit_test(rig_sim_msp25_test
  SOURCES rig_sim_msp25_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  TIMEOUT 120
  PROGRAM rig_sim_unit_tests)
rigloop_add_unit_test(rig_sim_disturbances_test
  SOURCES rig_sim_disturbances_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  TIMEOUT 120
  PROGRAM rig_sim_unit_tests)
# The compiled SUNDIALS kernels against the library's own serial vector and dense solver.
rigloop_add_unit_test(rig_sim_sundials_kernels_test
  SOURCES rig_sim_sundials_kernels_test.cpp
  DEPS rigloop_rig_sim SUNDIALS::cvode
  LABELS unit
  PROGRAM rig_sim_model_tests)
# The compiled SUNDIALS dispatch functions: bound in place of the library's, the library's bits.
rigloop_add_unit_test(rig_sim_sundials_dispatch_test
  SOURCES rig_sim_sundials_dispatch_test.cpp
  DEPS rigloop_rig_sim SUNDIALS::cvode
  LABELS unit)
# rig_sim's tanh and gas spring (solver.libm_functions false) against libm's.
rigloop_add_unit_test(rig_sim_exp_tanh_test
  SOURCES rig_sim_exp_tanh_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  PROGRAM rig_sim_model_tests)
rigloop_add_unit_test(rig_sim_gas_spring_test
  SOURCES rig_sim_gas_spring_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  PROGRAM rig_sim_model_tests)
# The quantiser's rounding against std::round, bit for bit.
rigloop_add_unit_test(rig_sim_noise_test
  SOURCES rig_sim_noise_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  PROGRAM rig_sim_model_tests)
rigloop_add_unit_test(rig_sim_plants_test
  SOURCES rig_sim_plants_test.cpp
  DEPS rigloop_rig_sim
  LABELS unit
  PROGRAM rig_sim_model_tests)
rigloop_add_unit_test(rig_config_test
  SOURCES rig_config_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM rig_sim_model_tests)
rigloop_add_unit_test(simulate_cli_test
  SOURCES simulate_cli_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 120
  PROGRAM rig_sim_unit_tests)
add_dependencies(simulate_cli_test rigloop)
rigloop_add_unit_test(rig_sim_node_test
  SOURCES rig_sim_node_test.cpp
  DEPS rigloop_services
  TIMEOUT 120
  PROGRAM services_process_tests)
add_dependencies(rig_sim_node_test rigloop)
rigloop_add_unit_test(rig_sim_multi_axis_test
  SOURCES rig_sim_multi_axis_test.cpp
  DEPS rigloop_services
  LABELS unit
  TIMEOUT 300
  PROGRAM rig_sim_model_tests)
add_dependencies(rig_sim_multi_axis_test rigloop)
# The measured modes: five 59 s replays, about 15 s of CPU, so not in the sanitized unit stage.
rigloop_add_unit_test(rig_sim_multi_axis_modes_test
  SOURCES rig_sim_multi_axis_modes_test.cpp
  DEPS rigloop_services
  TIMEOUT 300
  PROGRAM services_node_tests)
