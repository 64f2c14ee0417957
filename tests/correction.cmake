# correction: unit tests on fake plants (tests/correction/fake_plant.hpp).
rigloop_add_unit_test(correction_test
  SOURCES
    correction/spectral_inverse_test.cpp
    correction/session_test.cpp
    correction/safety_test.cpp
    correction/signals_test.cpp
  DEPS rigloop_correction
  TIMEOUT 120)
