# correction: inverse build, iteration update, drive safety and H1 on a 60 s record.
rigloop_add_benchmark(correction_bench
  SOURCES correction_bench.cpp
  DEPS rigloop_correction)
