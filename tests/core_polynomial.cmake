# Polynomial identification (issue 3): data sets, metrics, polynomial models and estimators.
rigloop_add_unit_test(io_data_test SOURCES io_data_test.cpp DEPS rigloop_core TIMEOUT 30)
rigloop_add_unit_test(fit_metrics_test SOURCES fit_metrics_test.cpp DEPS rigloop_core TIMEOUT 30)
