# Polynomial identification (issue 3): data sets, metrics, polynomial models and estimators.
rigloop_add_unit_test(io_data_test SOURCES io_data_test.cpp DEPS rigloop_core LABELS unit TIMEOUT 30 PROGRAM core_fast_tests)
rigloop_add_unit_test(fit_metrics_test SOURCES fit_metrics_test.cpp DEPS rigloop_core LABELS unit TIMEOUT 30 PROGRAM core_fast_tests)
rigloop_add_unit_test(polynomial_filter_test SOURCES polynomial_filter_test.cpp DEPS rigloop_core
                      LABELS unit
                      TIMEOUT 30
                      PROGRAM core_fast_tests)
rigloop_add_unit_test(polynomial_model_test SOURCES polynomial_model_test.cpp DEPS rigloop_core
                      LABELS unit
                      TIMEOUT 30
                      PROGRAM core_fast_tests)
rigloop_add_unit_test(polynomial_estimation_test SOURCES polynomial_estimation_test.cpp
                      DEPS rigloop_core LABELS unit TIMEOUT 60
                      PROGRAM services_data_tests)
rigloop_add_unit_test(csv_test SOURCES csv_test.cpp DEPS rigloop_services LABELS unit TIMEOUT 30 PROGRAM services_fast_tests)
rigloop_add_unit_test(g12_text_test SOURCES g12_text_test.cpp DEPS rigloop_services LABELS unit TIMEOUT 60 PROGRAM services_data_tests)
rigloop_add_unit_test(decimal_to_double_test SOURCES decimal_to_double_test.cpp DEPS rigloop_services LABELS unit TIMEOUT 60 PROGRAM services_data_tests)
rigloop_add_unit_test(identify_command_test SOURCES identify_command_test.cpp DEPS rigloop_core
                      LABELS unit
                      TIMEOUT 120
                      PROGRAM core_model_tests)
add_dependencies(identify_command_test rigloop)
rigloop_add_unit_test(polynomial_real_data_test SOURCES polynomial_real_data_test.cpp
                      DEPS rigloop_services LABELS unit TIMEOUT 60
                      PROGRAM services_data_tests)
