# DDS presence and liveliness as the ports use them (domain 76).
rigloop_add_unit_test(dds_liveliness_test
  SOURCES dds_liveliness_test.cpp
  DEPS rigloop_services
  TIMEOUT 180
  PROGRAM services_dds_tests)
