# core: the one drive check (core/drive_check) and the resampler.
rigloop_add_unit_test(drive_check_test
  SOURCES drive_check_test.cpp
  DEPS rigloop_core
  PROGRAM services_node_tests)
