# State-space identification: N4SID of order 8 on 2x2 data with N = 1e5, and ssest on the same.
rigloop_add_benchmark(state_space_bench
  SOURCES state_space_bench.cpp
  DEPS rigloop_core)
