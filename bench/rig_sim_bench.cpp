// Real-time factor of the MSP25 rig simulator: 60 s of a road-like random drive (the default
// correction::SynthesizeRoadReference profile: ISO 8608-like PSD, 0.3-30 Hz, bumps, peak 50 mm,
// 0.8 m/s) at 1024 Hz output / 4096 Hz controller, on each bundled rig config (and the lab rig with
// its disturbances). The counter real_time_factor = simulated seconds / CPU seconds. Figures:
// docs/performance.md. The road simulators (two-post half car, four-poster full car) play 20 s of
// the same profile on every pad: the front pads a road each side (seeds 1, 2), the rear pads the
// same roads 0.135 s later (a 2.70 m wheelbase at 20 m/s).
//   build-rig/bench/rig_sim_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "correction/reference_synthesis.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/config/rig_config.hpp"
#include "services/config/road_rig_config.hpp"

namespace {

using rigloop::rig_sim::Msp25Config;
using rigloop::rig_sim::Msp25Rig;

std::string ConfigPath(const char* name) {
  return std::string(RIGLOOP_SOURCE_DIR) + "/config/rigs/" + name + ".yaml";
}

void PlayRoad(benchmark::State& state, const char* config_name, double duration_s,
              bool monolithic) {
  Msp25Config config = rigloop::services::LoadRigConfig(ConfigPath(config_name));
  if (monolithic) {
    config.solver.formulation = rigloop::rig_sim::SolverFormulation::kMonolithic;
  }
  rigloop::correction::RoadReferenceOptions road;
  road.duration_s = duration_s;
  road.sample_rate_hz = config.rates.output_hz;
  const Eigen::VectorXd drive = rigloop::correction::SynthesizeRoadReference(road);
  Msp25Rig rig(config);
  long steps = 0, ticks = 0;
  for (auto _ : state) {
    const auto trace = rig.PlayTrace(drive, road.sample_rate_hz, {1});
    benchmark::DoNotOptimize(trace.response.displacement_m.data());
    steps += trace.solver.steps;
    ticks += static_cast<long>(drive.size() - 1) * 4;
  }
  state.counters["real_time_factor"] = benchmark::Counter(
      duration_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["steps_per_tick"] = static_cast<double>(steps) / static_cast<double>(ticks);
}

void PlayRoadOnRoadSimulator(benchmark::State& state, const char* config_name, double duration_s) {
  rigloop::rig_sim::RoadSimulatorRig rig(
      rigloop::services::LoadRoadRigConfig(ConfigPath(config_name)));
  const double fs = rig.sample_rate_hz();
  const Eigen::Index delay = static_cast<Eigen::Index>(std::lround(0.135 * fs));
  rigloop::correction::RoadReferenceOptions road;
  road.duration_s = duration_s;
  road.sample_rate_hz = fs;
  const Eigen::Index n = static_cast<Eigen::Index>(std::lround(duration_s * fs));
  const auto corners = rigloop::rig_sim::CornersOf(rig.config());
  Eigen::MatrixXd drives = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(corners.size()));
  for (std::size_t c = 0; c < corners.size(); ++c) {
    road.seed = corners[c].y_m < 0.0 ? 2 : 1;  // right side: another road
    const Eigen::VectorXd profile = rigloop::correction::SynthesizeRoadReference(road);
    const Eigen::Index lag = corners[c].front ? 0 : delay;
    const Eigen::Index m = std::min<Eigen::Index>(n, profile.size()) - lag;
    drives.col(static_cast<Eigen::Index>(c)).segment(lag, m) = profile.head(m);
  }
  long steps = 0, ticks = 0;
  for (auto _ : state) {
    const auto trace = rig.PlayTrace(drives, fs, {1});
    benchmark::DoNotOptimize(trace.response.samples.data());
    steps += trace.solver.steps;
    ticks += static_cast<long>(n - 1) * 4;
  }
  state.counters["real_time_factor"] = benchmark::Counter(
      duration_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["steps_per_tick"] = static_cast<double>(steps) / static_cast<double>(ticks);
}

void BM_Road60sBypassClosed(benchmark::State& s) { PlayRoad(s, "msp25_bypass_closed", 60, false); }
void BM_Road60sBypassOpen(benchmark::State& s) { PlayRoad(s, "msp25_bypass_open", 60, false); }
void BM_Road60sNoSpecimen(benchmark::State& s) { PlayRoad(s, "msp25_no_specimen", 60, false); }
// The lab rig: bypass closed with the disturbances on (217.5 Hz supply ripple, 252 Hz frame).
void BM_Road60sLab(benchmark::State& s) { PlayRoad(s, "msp25_lab", 60, false); }
// The reference formulation (CVodeReInit at every tick) on 5 s, for comparison.
void BM_Road5sBypassClosedMonolithic(benchmark::State& s) {
  PlayRoad(s, "msp25_bypass_closed", 5, true);
}

void BM_Road20sTwoPostHalfCar(benchmark::State& s) {
  PlayRoadOnRoadSimulator(s, "two_post_halfcar", 20);
}
void BM_Road20sFourPoster(benchmark::State& s) { PlayRoadOnRoadSimulator(s, "four_poster", 20); }

BENCHMARK(BM_Road60sBypassClosed)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road60sBypassOpen)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road60sNoSpecimen)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road60sLab)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road5sBypassClosedMonolithic)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road20sTwoPostHalfCar)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_Road20sFourPoster)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
