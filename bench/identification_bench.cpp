// Polynomial identification speed: ARX(4,4,1) by block QR, OE(3,4,1) and BJ(3,3,4,4,1) by
// Levenberg-Marquardt (full estimate: IV4/Hannan-Rissanen start, coarse-to-fine, refinement),
// at N = 1e4, 1e5 and 1e6 samples of a 4th-order BJ system driven by white noise (seeded), and
// BJ(2,2,2,2,1) at N = 2e4 (the structure bench/peers/run times against scipy), and the PEM
// pass's filters alone (BM_Filter, BM_Filter2).
// Run: build/bench/identification_bench --benchmark_counters_tabular=true
#include <map>
#include <random>

#include <benchmark/benchmark.h>

#include "core/polynomial_estimation.hpp"
#include "core/polynomial_filter.hpp"

namespace {

using rigloop::core::IoData;
using rigloop::core::PolynomialModel;
using rigloop::core::PolynomialOrders;

Eigen::VectorXd V(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v(i++) = x;
  return v;
}

// y = B/F u + C/D e with B = [1 0.5 0.25], C = [1 0.5 0.2 0.1], D = [1 -0.9 0.3 0.1 -0.05],
// F = [1 -1.2 0.8 -0.3 0.1], nk = 1: the BJ(3,3,4,4,1) structure of the seed paper.
const IoData& Data(Eigen::Index n) {
  static std::map<Eigen::Index, IoData> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  std::mt19937 rng(2024);
  std::normal_distribution<double> dist(0.0, 1.0);
  Eigen::VectorXd u(n);
  Eigen::VectorXd e(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    u(t) = dist(rng);
    e(t) = 0.3 * dist(rng);
  }
  const PolynomialModel truth =
      PolynomialModel::Siso(V({1.0}), V({1.0, 0.5, 0.25}), V({1.0, 0.5, 0.2, 0.1}),
                            V({1.0, -0.9, 0.3, 0.1, -0.05}), V({1.0, -1.2, 0.8, -0.3, 0.1}), 1);
  const Eigen::VectorXd y = truth.Simulate(u) + rigloop::core::Filter(truth.c(), truth.d(), e);
  return cache.emplace(n, IoData::Siso(u, y)).first->second;
}

void Run(benchmark::State& state, const PolynomialOrders& orders) {
  const IoData& data = Data(state.range(0));
  int iterations = 0;
  for (auto _ : state) {
    const auto est = rigloop::core::EstimatePem(data, orders);
    iterations = est.summary.iterations;
    benchmark::DoNotOptimize(est.model.Parameters().data());
  }
  state.counters["lm_iterations"] = iterations;
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void BM_Arx_4_4_1(benchmark::State& s) { Run(s, PolynomialOrders::Arx(4, 4, 1)); }
void BM_Oe_3_4_1(benchmark::State& s) { Run(s, PolynomialOrders::Oe(3, 4, 1)); }
void BM_Bj_3_3_4_4_1(benchmark::State& s) { Run(s, PolynomialOrders::Bj(3, 3, 4, 4, 1)); }
// The peer comparison's case (bench/peers/run, against scipy): a BJ below the true structure,
// so the residuals at the optimum are coloured and Gauss-Newton alone converges linearly.
void BM_Bj_2_2_2_2_1(benchmark::State& s) { Run(s, PolynomialOrders::Bj(2, 2, 2, 2, 1)); }

BENCHMARK(BM_Arx_4_4_1)->RangeMultiplier(10)->Range(10000, 1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Oe_3_4_1)->RangeMultiplier(10)->Range(10000, 1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Bj_3_3_4_4_1)
    ->RangeMultiplier(10)
    ->Range(10000, 1000000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Bj_2_2_2_2_1)->Arg(20000)->Unit(benchmark::kMillisecond);

// The PEM pass's filters alone on 2e4 samples (docs/performance.md, "fourth pass"): one signal
// (FilterRaw) or two through one filter (FilterRaw2), args {taps, denominator order}; the
// orders where the moving average runs fused into the recursion and beyond them.
void FilterCase(benchmark::State& s, bool pair) {
  const Eigen::Index n = 20000;
  const int taps = static_cast<int>(s.range(0));
  const int order = static_cast<int>(s.range(1));
  std::mt19937 rng(7);
  std::normal_distribution<double> dist(0.0, 1.0);
  Eigen::VectorXd x1(n), x2(n), y1(n), y2(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    x1(t) = dist(rng);
    x2(t) = dist(rng);
  }
  Eigen::VectorXd num = Eigen::VectorXd::Constant(taps, 0.3);
  num(0) = 1.0;
  Eigen::VectorXd den = V({1.0});
  for (int k = 0; k < order; ++k) den = rigloop::core::PolyMultiply(den, V({1.0, -0.5}));
  for (auto _ : s) {
    if (pair) {
      rigloop::core::FilterRaw2(num.data(), taps, den.data(), order + 1, 0, x1.data(), y1.data(),
                                x2.data(), y2.data(), n);
    } else {
      rigloop::core::FilterRaw(num.data(), taps, den.data(), order + 1, 0, x1.data(), y1.data(),
                               n);
    }
    benchmark::DoNotOptimize(y1.data());
    benchmark::DoNotOptimize(y2.data());
  }
}
void BM_Filter(benchmark::State& s) { FilterCase(s, false); }
void BM_Filter2(benchmark::State& s) { FilterCase(s, true); }
BENCHMARK(BM_Filter)->ArgsProduct({{1, 3}, {2, 4, 6}})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Filter2)->ArgsProduct({{1, 3}, {2, 3, 4}})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
