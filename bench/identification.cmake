# Polynomial identification: ARX(4,4,1), OE(3,4,1), BJ(3,3,4,4,1) at N = 1e4, 1e5, 1e6.
rigloop_add_benchmark(identification_bench
  SOURCES identification_bench.cpp
  DEPS rigloop_core)
