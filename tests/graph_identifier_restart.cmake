# The process graph: the identifier node killed while it fits (domain 75).
rigloop_add_unit_test(graph_identifier_restart_test
  SOURCES graph_identifier_restart_test.cpp
  DEPS rigloop_services
  TIMEOUT 600
  LABELS campaign
  PROGRAM campaign_short_tests_2)
add_dependencies(graph_identifier_restart_test rigloop)
