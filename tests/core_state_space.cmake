# State-space (subspace, PEM) and Hammerstein-Wiener identification tests.
rigloop_add_unit_test(state_space_subspace_test
  SOURCES state_space_subspace_test.cpp state_space_test_data.cpp
  DEPS rigloop_core
  LABELS unit
  TIMEOUT 120)
rigloop_add_unit_test(state_space_pem_test
  SOURCES state_space_pem_test.cpp state_space_test_data.cpp
  DEPS rigloop_core
  LABELS unit
  TIMEOUT 120)
rigloop_add_unit_test(hammerstein_wiener_test
  SOURCES hammerstein_wiener_test.cpp state_space_test_data.cpp
  DEPS rigloop_core
  LABELS unit
  TIMEOUT 120)
rigloop_add_unit_test(identify_state_space_cli_test
  SOURCES identify_state_space_cli_test.cpp
  DEPS rigloop_core
  LABELS unit
  TIMEOUT 900)
add_dependencies(identify_state_space_cli_test rigloop)
