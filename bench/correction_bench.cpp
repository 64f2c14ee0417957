// Benchmarks of the correction library on a 60 s record at 1024 Hz (61,440 samples): building
// the frequency-domain inverse from a model's G, one iteration's update Q[u + gamma L e], and
// the drive safety check. Figures go to docs/performance.md.
#include <complex>
#include <numbers>

#include <benchmark/benchmark.h>

#include "correction/drive_safety.hpp"
#include "correction/frf.hpp"
#include "correction/inverse.hpp"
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

}  // namespace

BENCHMARK_MAIN();
