# Model selection (core/model_spec, model_family, model_selection): the spec grammar, the family
# registry and the fit-score-rank path that `rigloop identify` and campaigns share.
rigloop_add_unit_test(model_spec_test SOURCES model_spec_test.cpp DEPS rigloop_core
                      LABELS unit TIMEOUT 30
                      PROGRAM core_fast_tests)
rigloop_add_unit_test(model_selection_test SOURCES model_selection_test.cpp DEPS rigloop_core
                      LABELS unit TIMEOUT 120
                      PROGRAM core_model_tests)
rigloop_add_unit_test(estimation_stop_test SOURCES estimation_stop_test.cpp DEPS rigloop_core
                      LABELS unit TIMEOUT 300
                      PROGRAM services_unit_tests)
