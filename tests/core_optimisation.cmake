# The Levenberg-Marquardt minimiser behind the PEM, ssest and Hammerstein-Wiener estimators.
rigloop_add_unit_test(levenberg_marquardt_test SOURCES levenberg_marquardt_test.cpp
                      DEPS rigloop_core LABELS unit TIMEOUT 30
                      PROGRAM core_fast_tests)
