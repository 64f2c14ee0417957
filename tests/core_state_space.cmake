# State-space (subspace, PEM) and Hammerstein-Wiener identification tests.
# The systems and data sets the three programs share, compiled once for them.
add_library(rigloop_state_space_test_data STATIC state_space_test_data.cpp)
target_link_libraries(rigloop_state_space_test_data PUBLIC rigloop_core rigloop_test_support)
rigloop_test_options(rigloop_state_space_test_data)
target_precompile_headers(rigloop_state_space_test_data REUSE_FROM rigloop_test_pch)
rigloop_add_unit_test(state_space_subspace_test
  SOURCES state_space_subspace_test.cpp
  DEPS rigloop_core rigloop_state_space_test_data
  LABELS unit
  TIMEOUT 120
  PROGRAM core_model_tests)
rigloop_add_unit_test(state_space_pem_test
  SOURCES state_space_pem_test.cpp
  DEPS rigloop_core rigloop_state_space_test_data
  LABELS unit
  TIMEOUT 120
  PROGRAM core_model_tests)
rigloop_add_unit_test(hammerstein_wiener_test
  SOURCES hammerstein_wiener_test.cpp
  DEPS rigloop_core rigloop_state_space_test_data
  LABELS unit
  TIMEOUT 120
  PROGRAM core_model_tests)
rigloop_add_unit_test(identify_state_space_cli_test
  SOURCES identify_state_space_cli_test.cpp
  DEPS rigloop_core
  LABELS unit
  TIMEOUT 900)
add_dependencies(identify_state_space_cli_test rigloop)
