// Time-history input speed (services/io): the CSV parser (ParseCsv, and ParseCsvByLines, the
// line-by-line definition it replaced, for comparison), the RPC III parser (FLOATING_POINT and
// SHORT_INTEGER) and ReadTimeHistory of whole files, on 1e6 samples of 2 channels (seeded white
// noise, written as rigloop writes them: CSV `t,u,y` with t at %.10f and values at %.12g).
// bytes_per_second is the input's size over the CPU time.
// Run: build/bench/io_bench --benchmark_counters_tabular=true
#include <unistd.h>

#include <cstdio>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "services/io/csv.hpp"
#include "services/io/rpc3.hpp"
#include "services/io/time_history.hpp"

namespace {

namespace io = rigloop::services::io;

constexpr Eigen::Index kSamples = 1000000;

io::TimeHistory Record() {
  std::mt19937 rng(2024);
  std::normal_distribution<double> dist(0.0, 1.0);
  io::TimeHistory h;
  h.source = "bench";
  h.sample_rate_hz = 1000.0;
  h.names = {"u", "y"};
  h.units = {"mm", "mm"};
  h.values.resize(kSamples, 2);
  for (Eigen::Index i = 0; i < kSamples; ++i) {
    h.values(i, 0) = dist(rng);
    h.values(i, 1) = 0.7 * h.values(i, 0) + 0.3 * dist(rng);
  }
  return h;
}

// The record written once per format into this process's own file, removed at exit.
class Files {
 public:
  Files() {
    const io::TimeHistory h = Record();
    const std::string base = "/tmp/rigloop_io_bench_" + std::to_string(::getpid());
    csv_ = base + ".csv";
    float_ = base + "_float.rsp";
    short_ = base + "_short.rsp";
    io::WriteTimeHistory(csv_, h);
    io::TimeHistoryWriteOptions f;
    f.rpc3.data_type = io::Rpc3DataType::kFloatingPoint;
    io::WriteTimeHistory(float_, h, f);
    io::TimeHistoryWriteOptions s;
    s.rpc3.data_type = io::Rpc3DataType::kShortInteger;
    io::WriteTimeHistory(short_, h, s);
  }
  ~Files() {
    std::remove(csv_.c_str());
    std::remove(float_.c_str());
    std::remove(short_.c_str());
  }
  const std::string& csv() const { return csv_; }
  const std::string& float_rpc3() const { return float_; }
  const std::string& short_rpc3() const { return short_; }

 private:
  std::string csv_, float_, short_;
};

const Files& TheFiles() {
  static const Files files;
  return files;
}

std::string Slurp(const std::string& path) {
  std::string bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  char buffer[1 << 16];
  std::size_t got;
  while ((got = std::fread(buffer, 1, sizeof buffer, f)) > 0) bytes.append(buffer, got);
  std::fclose(f);
  return bytes;
}

long FileSize(const std::string& path) { return static_cast<long>(Slurp(path).size()); }

void BM_ParseCsv(benchmark::State& state) {
  const std::string text = Slurp(TheFiles().csv());
  for (auto _ : state) {
    const io::CsvTable t = io::ParseCsv(text, "bench.csv");
    benchmark::DoNotOptimize(t.values.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}

void BM_ParseCsvByLines(benchmark::State& state) {
  const std::string text = Slurp(TheFiles().csv());
  for (auto _ : state) {
    const io::CsvTable t = io::ParseCsvByLines(text, "bench.csv");
    benchmark::DoNotOptimize(t.values.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}

void ParseRpc3(benchmark::State& state, const std::string& path) {
  const std::string bytes = Slurp(path);
  for (auto _ : state) {
    const io::Rpc3TimeHistory h = io::ParseRpc3(bytes, "bench.rsp");
    benchmark::DoNotOptimize(h.channels[0].values.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes.size()));
}
void BM_ParseRpc3Float(benchmark::State& s) { ParseRpc3(s, TheFiles().float_rpc3()); }
void BM_ParseRpc3Short(benchmark::State& s) { ParseRpc3(s, TheFiles().short_rpc3()); }

// The whole reading as a command does it: the file read, parsed, `t` checked and dropped.
void ReadFile(benchmark::State& state, const std::string& path) {
  for (auto _ : state) {
    const io::TimeHistory h = io::ReadTimeHistory(path);
    benchmark::DoNotOptimize(h.values.data());
  }
  state.SetBytesProcessed(state.iterations() * FileSize(path));
}
void BM_ReadTimeHistoryCsv(benchmark::State& s) { ReadFile(s, TheFiles().csv()); }
void BM_ReadTimeHistoryRpc3Float(benchmark::State& s) { ReadFile(s, TheFiles().float_rpc3()); }
void BM_ReadTimeHistoryRpc3Short(benchmark::State& s) { ReadFile(s, TheFiles().short_rpc3()); }

BENCHMARK(BM_ParseCsv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseCsvByLines)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseRpc3Float)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseRpc3Short)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadTimeHistoryCsv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadTimeHistoryRpc3Float)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadTimeHistoryRpc3Short)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
