# The identifier node in this process: Stop() ends a fit under way (domain 226).
rigloop_add_unit_test(identifier_node_test
  SOURCES identifier_node_test.cpp
  DEPS rigloop_services
  TIMEOUT 300
  PROGRAM services_node_tests)
