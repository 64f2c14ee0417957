# Studies: programs that measure a method before it is built (docs/correction.md names each one's
# command and results). Not benchmarks and not tests: CI builds them and runs none.
# model_correction_study: the remote accelerations corrected on a nonlinear model of the rig.
add_executable(model_correction_study model_correction_study.cpp)
target_link_libraries(model_correction_study PRIVATE rigloop_services rigloop_rig_sim
                                                     rigloop_correction)
rigloop_target_options(model_correction_study)
target_compile_definitions(model_correction_study
                           PRIVATE RIGLOOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
