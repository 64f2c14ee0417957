# The controller bridge (issue 13): the file-exchange protocol, the bridge's rig against the
# stand-in controller in process, and campaigns through `rigloop node bridge` as processes
# (domains 86-89).
rigloop_add_unit_test(file_exchange_test
  SOURCES file_exchange_test.cpp
  DEPS rigloop_services
  LABELS unit
  PROGRAM services_unit_tests)
rigloop_add_unit_test(file_exchange_rig_test
  SOURCES file_exchange_rig_test.cpp
  DEPS rigloop_services
  TIMEOUT 120
  PROGRAM services_process_tests)
rigloop_add_unit_test(bridge_graph_test
  SOURCES bridge_graph_test.cpp
  DEPS rigloop_services
  TIMEOUT 600
  LABELS campaign
  PROGRAM campaign_short_tests_1)
add_dependencies(bridge_graph_test rigloop)
