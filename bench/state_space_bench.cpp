// Subspace (N4SID, MOESP) and state-space PEM (ssest) on a seeded 8th-order 2x2 innovations
// model, N samples (default 1e5). Run:
//   build/bench/state_space_bench --benchmark_filter=. --benchmark_min_time=1x
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <string>

#include "core/state_space_model.hpp"
#include "core/state_space_pem.hpp"
#include "core/state_space_subspace.hpp"

namespace {

using Eigen::MatrixXd;

struct Data {
  MatrixXd u, y;
};

// Four lightly damped modes (|p| 0.9 .. 0.98), random B, C, K (scaled so that A - K C is
// stable); white unit inputs, innovations e std 0.1 (the optimal loss det(Lambda) is 1e-4).
const Data& Record(Eigen::Index n) {
  static Data data;
  if (data.u.rows() == n) return data;
  std::mt19937 rng(2024);
  std::normal_distribution<double> g(0.0, 1.0);
  MatrixXd a = MatrixXd::Zero(8, 8);
  const double radius[4] = {0.98, 0.95, 0.92, 0.9};
  const double angle[4] = {0.1, 0.4, 0.9, 1.8};
  for (int i = 0; i < 4; ++i) {
    a(2 * i, 2 * i) = a(2 * i + 1, 2 * i + 1) = radius[i] * std::cos(angle[i]);
    a(2 * i, 2 * i + 1) = -radius[i] * std::sin(angle[i]);
    a(2 * i + 1, 2 * i) = radius[i] * std::sin(angle[i]);
  }
  MatrixXd b(8, 2), c(2, 8), k(8, 2);
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = g(rng);
  for (Eigen::Index i = 0; i < c.size(); ++i) c(i) = g(rng);
  for (Eigen::Index i = 0; i < k.size(); ++i) k(i) = 0.1 * g(rng);
  // A valid innovations model needs a stable predictor A - K C: shrink K until it is.
  while (rigloop::core::SpectralRadius(a - k * c) >= 0.99) k *= 0.7;
  MatrixXd b_aug(8, 4);
  b_aug << b, k;
  MatrixXd d_aug = MatrixXd::Zero(2, 4);
  d_aug.rightCols(2).setIdentity();
  MatrixXd ue(n, 4);
  for (Eigen::Index t = 0; t < n; ++t) {
    ue(t, 0) = g(rng);
    ue(t, 1) = g(rng);
    ue(t, 2) = 0.1 * g(rng);
    ue(t, 3) = 0.1 * g(rng);
  }
  data.u = ue.leftCols(2);
  data.y = rigloop::core::StateSpaceModel(a, b_aug, c, d_aug).Simulate(ue);
  return data;
}

void BM_Subspace(benchmark::State& state, rigloop::core::SubspaceWeighting weighting) {
  const Data& d = Record(state.range(0));
  rigloop::core::SubspaceOptions options;
  options.order = 8;
  options.weighting = weighting;
  double loss = 0.0;
  for (auto _ : state) {
    const auto result = rigloop::core::EstimateSubspace(d.u, d.y, options);
    loss = result.loss;
  }
  state.SetLabel("loss " + std::to_string(loss));
}

void BM_Ssest(benchmark::State& state) {
  const Data& d = Record(state.range(0));
  rigloop::core::SubspaceOptions options;
  options.order = 8;
  for (auto _ : state) {
    rigloop::core::SubspaceResult start;
    const auto result = rigloop::core::EstimateStateSpacePem(d.u, d.y, options, {}, 1.0, &start);
    state.SetLabel("n4sid loss " + std::to_string(start.loss) + ", ssest loss " +
                   std::to_string(result.summary.loss) + ", " +
                   std::to_string(result.summary.iterations) + " iterations");
  }
}

BENCHMARK_CAPTURE(BM_Subspace, n4sid, rigloop::core::SubspaceWeighting::kN4sid)
    ->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Subspace, moesp, rigloop::core::SubspaceWeighting::kMoesp)
    ->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ssest)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
