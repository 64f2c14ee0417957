// Benchmarks of the correction library on a 60 s record at 1024 Hz (61,440 samples): building
// the frequency-domain inverse from a model's G, one iteration's update Q[u + gamma L e], and
// the drive safety check; the same for 1, 2 and 4 channels (the matrix inverse and one step of
// the multi-channel session). Figures go to docs/performance.md.
#include <complex>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "correction/drive_safety.hpp"
#include "correction/frf.hpp"
#include "correction/inverse.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "correction/multi_channel_session.hpp"
#include "correction/reference_synthesis.hpp"

namespace {

using rigloop::correction::FrequencyDomainInverse;

// A 20 Hz, zeta 0.5 second-order loop with one sample of delay, evaluated analytically.
Eigen::VectorXcd Loop(const Eigen::VectorXd& omega) {
  const double fs = 1024.0, wn = 2.0 * std::numbers::pi * 20.0 / fs, zeta = 0.5;
  const double r = std::exp(-zeta * wn), th = wn * std::sqrt(1.0 - zeta * zeta);
  const double a1 = -2.0 * r * std::cos(th), a2 = r * r, b = 0.5 * (1.0 + a1 + a2);
  Eigen::VectorXcd g(omega.size());
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    const std::complex<double> z1 = std::polar(1.0, -omega[k]);
    g[k] = z1 * b * (1.0 + z1) / (1.0 + a1 * z1 + a2 * z1 * z1);
  }
  return g;
}

Eigen::VectorXd Road() {
  rigloop::correction::RoadReferenceOptions o;
  return rigloop::correction::SynthesizeRoadReference(o);
}

void BM_BuildInverse(benchmark::State& state) {
  for (auto _ : state) {
    auto inverse = FrequencyDomainInverse::Build(Loop, 61440, 1024.0, {});
    benchmark::DoNotOptimize(inverse.inverse_response().data());
  }
}
BENCHMARK(BM_BuildInverse)->Unit(benchmark::kMillisecond);

void BM_IterationUpdate(benchmark::State& state) {
  const auto inverse = FrequencyDomainInverse::Build(Loop, 61440, 1024.0, {});
  const Eigen::VectorXd r = Road();
  const Eigen::VectorXd e = 0.01 * r;
  for (auto _ : state) {
    Eigen::VectorXd u = inverse.Update(r, e, 1.0);
    benchmark::DoNotOptimize(u.data());
  }
}
BENCHMARK(BM_IterationUpdate)->Unit(benchmark::kMillisecond);

void BM_MakeSafeDrive(benchmark::State& state) {
  const Eigen::VectorXd r = Road();
  for (auto _ : state) {
    auto safe = rigloop::correction::MakeSafeDrive(r, 1024.0, {}, {});
    benchmark::DoNotOptimize(safe.drive_m.data());
  }
}
BENCHMARK(BM_MakeSafeDrive)->Unit(benchmark::kMillisecond);

void BM_FrfH1(benchmark::State& state) {
  const Eigen::VectorXd u = Road();
  const Eigen::VectorXd y = 0.9 * u;
  for (auto _ : state) {
    auto frf = rigloop::correction::EstimateFrfH1(u, y, 1024.0, {});
    benchmark::DoNotOptimize(frf.response.data());
  }
}
BENCHMARK(BM_FrfH1)->Unit(benchmark::kMillisecond);

// An n x n coupled G: the loop on the diagonal, 0.3 times the loop delayed by a sample off it.
std::vector<Eigen::MatrixXcd> Coupled(const Eigen::VectorXd& omega, Eigen::Index n) {
  const Eigen::VectorXcd g = Loop(omega);
  std::vector<Eigen::MatrixXcd> out;
  out.reserve(static_cast<std::size_t>(omega.size()));
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    Eigen::MatrixXcd m = Eigen::MatrixXcd::Constant(n, n, 0.3 * g[k] * std::polar(1.0, -omega[k]));
    m.diagonal().setConstant(g[k]);
    out.push_back(m);
  }
  return out;
}

rigloop::correction::MultiChannelInverse CoupledInverse(Eigen::Index n) {
  return rigloop::correction::MultiChannelInverse::Build(
      [n](const Eigen::VectorXd& w) { return Coupled(w, n); }, 61440, 1024.0, {});
}

Eigen::MatrixXd RoadColumns(Eigen::Index n) {
  Eigen::MatrixXd r(61440, n);
  for (Eigen::Index c = 0; c < n; ++c) {
    rigloop::correction::RoadReferenceOptions o;
    o.seed = 1 + static_cast<std::uint64_t>(c);
    r.col(c) = rigloop::correction::SynthesizeRoadReference(o);
  }
  return r;
}

void BM_MultiChannelBuildInverse(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  for (auto _ : state) {
    auto inverse = CoupledInverse(n);
    benchmark::DoNotOptimize(inverse.lambda().data());
  }
}
BENCHMARK(BM_MultiChannelBuildInverse)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

// Q[u + gamma L e] for n drive and n controlled channels.
void BM_MultiChannelUpdate(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const auto inverse = CoupledInverse(n);
  const Eigen::MatrixXd r = RoadColumns(n);
  const Eigen::MatrixXd e = 0.01 * r;
  for (auto _ : state) {
    Eigen::MatrixXd u = inverse.Update(r, e, 1.0);
    benchmark::DoNotOptimize(u.data());
  }
}
BENCHMARK(BM_MultiChannelUpdate)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

// One iteration's whole correction arithmetic in the session: SubmitResponse (metrics per channel,
// the decision, the taper of the error, the update, MakeSafeDrive on every drive channel). The
// same response every time: each step is rolled back and computes the next drive (the same work
// as an accepted one); the roll-back limit is set out of reach. Second argument: the learning
// mode (0 none, 1 least_squares, 2 broyden): with learning, each step also adds its pair and
// rebuilds G and L on every bin (multi_channel_learning.hpp).
void BM_MultiChannelSessionStep(benchmark::State& state) {
  using namespace rigloop::correction;
  const Eigen::Index n = state.range(0);
  const MatrixLearningMode modes[] = {MatrixLearningMode::kNone, MatrixLearningMode::kLeastSquares,
                                      MatrixLearningMode::kBroyden};
  const MatrixLearningMode learning = modes[state.range(1)];
  const auto inverse = std::make_shared<const MultiChannelInverse>(CoupledInverse(n));
  const Eigen::MatrixXd r = 0.01 * RoadColumns(n);
  std::vector<DriveChannelLimits> drives;
  std::vector<std::string> controlled;
  for (Eigen::Index c = 0; c < n; ++c) {
    drives.push_back({"drive" + std::to_string(c), {}});
    controlled.push_back("response" + std::to_string(c));
  }
  MultiChannelOptions options;
  options.tolerance_percent = 0.0;
  options.max_iterations = 1 << 30;
  options.max_consecutive_rollbacks = 1 << 30;
  options.gain_reduction = 0.999999;
  options.learning.mode = learning;
  MultiChannelSession session(r, 1024.0, drives, controlled, options, inverse);
  const Eigen::MatrixXd y = 0.9 * r;
  for (auto _ : state) {
    MultiChannelRecord record = session.SubmitResponse(y);
    benchmark::DoNotOptimize(record.worst_percent);
  }
}
BENCHMARK(BM_MultiChannelSessionStep)
    ->ArgsProduct({{1, 2, 4}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
