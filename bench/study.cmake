# Studies: programs that measure a method before it is built (docs/correction.md names each one's
# command and results). Not benchmarks and not tests: built with them, run by no CI stage.
# model_correction_study: the remote accelerations corrected on a nonlinear model of the rig; it
# records the references of the multi-axis tests with their helper (tests/support), so it is
# built with the tests.
if(TARGET rigloop_test_support)
  add_executable(model_correction_study model_correction_study.cpp)
  target_link_libraries(model_correction_study PRIVATE rigloop_services rigloop_rig_sim
                                                       rigloop_correction rigloop_test_support)
  rigloop_target_options(model_correction_study)
endif()
