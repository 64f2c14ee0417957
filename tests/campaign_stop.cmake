# campaign: stopping on SIGINT/SIGTERM and resuming, and the up-front bounds (runs rigloop).
rigloop_add_unit_test(campaign_stop_test
  SOURCES campaign/campaign_stop_test.cpp
  DEPS rigloop_services
  LABELS campaign
  TIMEOUT 900
  PROGRAM campaign_medium_tests)
add_dependencies(campaign_stop_test rigloop)
