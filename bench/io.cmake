# Time-history input: CSV and RPC III parsing (MB/s) and whole-file reads, 1e6 samples.
rigloop_add_benchmark(io_bench
  SOURCES io_bench.cpp
  DEPS rigloop_services)
