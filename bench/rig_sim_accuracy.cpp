// The MSP25 simulator's integration error at the transducers: each integrator setting (CVODE's
// highest BDF order, the spool's RK4 substeps per controller period) plays 60 s of the default
// road reference (correction::SynthesizeRoadReference, seed 1 unless --seed: the drive of
// `rigloop reference --kind road --duration 60 --rate 1024 --seed 1`) on each MSP25 rig config, and
// its anti-alias filter outputs (before the noise, the mains pickup and the quantisation) are
// compared with a reference solution of the same rig and drive integrated far tighter
// (solver.relative_tolerance 1e-9, the absolute tolerances scaling with it, order 5, the spool on
// 16 substeps, libm's functions). Each setting uses rig_sim's tanh and gas spring
// (solver.libm_functions false) unless it says "libm". Errors are in the transducer's LSB (q = 2 range / 2^bits: 3.81 µm, 0.763 N). The
// row "reference at 1e-10" is the reference's own error (the same at rtol 1e-10). The loop closes
// on the noisy quantised displacement of every variant (the same noise stream), so the errors
// include what the loop makes of a measurement that flips by an LSB. Figures: docs/performance.md,
// "Issue 17, sixth pass".
// "steps per tick" counts CVODE's steps per controller period of the rig (rates.controller_hz).
// With --forms it prints instead the criterion of docs/performance.md, "Issue 17, ninth pass",
// on the two forms of solver.libm_functions at the rig's own solver settings: for each rig and
// channel the rms errors of 5 tolerance nudges (rtol (1 + k 1e-6), k = -2..2) x the drive seeds
// F..F+N-1 (--first-seed F, default 1; --seeds N, default 8) per form, each against the
// reference of its drive; their means, the paired differences (false - true, same drive and
// nudge), their standard error, and the verdicts of the two criteria there (ReportForms).
//   build/bench/rig_sim_accuracy [--seed N | --forms [--first-seed F] [--seeds N]]
//       [rig names or FILE.yaml...]
//   (default: seed 1, the four below; a name is config/rigs/NAME.yaml)
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>
#include <system_error>
#include <vector>

#include "correction/reference_synthesis.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/config/rig_config.hpp"

namespace {

using rigloop::rig_sim::Msp25Config;
using rigloop::rig_sim::Msp25Rig;
using rigloop::rig_sim::Msp25Trace;

struct Setting {
  const char* name;
  double relative_tolerance;  // 0: the config's
  int max_order;
  int spool_substeps;
  bool libm_functions = false;
};

struct Error {
  double rms = 0.0, max = 0.0;
};

Error Compare(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double lsb) {
  Error e;
  const Eigen::ArrayXd d = (a - b).array().abs() / lsb;
  e.rms = std::sqrt(d.square().mean());
  e.max = d.maxCoeff();
  return e;
}

Eigen::VectorXd RoadDrive(const Msp25Config& config, std::uint64_t seed) {
  rigloop::correction::RoadReferenceOptions road;
  road.duration_s = 60.0;
  road.sample_rate_hz = config.rates.output_hz;
  road.seed = seed;
  return rigloop::correction::SynthesizeRoadReference(road);
}

Msp25Trace Play(Msp25Config config, const Setting& s, const Eigen::VectorXd& drive) {
  if (s.relative_tolerance > 0.0) config.solver.relative_tolerance = s.relative_tolerance;
  config.solver.max_order = s.max_order;
  config.solver.spool_substeps = s.spool_substeps;
  config.solver.libm_functions = s.libm_functions;
  Msp25Rig rig(config);
  return rig.PlayTrace(drive, config.rates.output_hz, {1});
}

// The rms errors of one channel over the runs, per form (the same drive and nudge at index i).
struct FormRuns {
  std::vector<double> libm, own;
};

// The criterion, set before it was measured: the false form's mean within 3 % of libm's, the
// difference of the means not more than 2 standard errors of the paired differences, and (for
// the displacement) the false form's mean below 0.1 LSB. Prints one row; true if it passes.
// The row also gives the second criterion, set after the first had failed on seeds 1-8 (by a
// lower error of the false form) and before it was measured on seeds 9-16: "no worse", the false
// form's mean not more than 3 % above libm's, not more than 2 standard errors above it, and the
// displacement's below 0.1 LSB.
bool ReportForms(const std::string& rig, const char* channel, const FormRuns& runs,
                 bool displacement) {
  const auto n = static_cast<double>(runs.libm.size());
  double mean_libm = 0.0, mean_own = 0.0, min_libm = 1e300, max_libm = 0.0;
  double min_own = 1e300, max_own = 0.0;
  for (std::size_t i = 0; i < runs.libm.size(); ++i) {
    mean_libm += runs.libm[i] / n;
    mean_own += runs.own[i] / n;
    min_libm = std::min(min_libm, runs.libm[i]);
    max_libm = std::max(max_libm, runs.libm[i]);
    min_own = std::min(min_own, runs.own[i]);
    max_own = std::max(max_own, runs.own[i]);
  }
  const double diff = mean_own - mean_libm;
  double ss = 0.0;
  for (std::size_t i = 0; i < runs.libm.size(); ++i) {
    const double d = runs.own[i] - runs.libm[i] - diff;
    ss += d * d;
  }
  const double se = std::sqrt(ss / (n - 1.0) / n);
  const bool within = std::abs(diff) <= 0.03 * mean_libm;
  const bool unresolved = std::abs(diff) <= 2.0 * se;
  const bool below = !displacement || mean_own < 0.1;
  const bool pass = within && unresolved && below;
  const bool no_worse = diff <= 0.03 * mean_libm && diff <= 2.0 * se && below;
  std::printf(
      "| %s | %s | %.0f | %.4f (%.4f-%.4f) | %.4f (%.4f-%.4f) | %+.2f %% | %.2f %% | %s | %s |\n",
      rig.c_str(), channel, n, mean_libm, min_libm, max_libm, mean_own, min_own, max_own,
      100.0 * diff / mean_libm, 200.0 * se / mean_libm, pass ? "pass" : "FAIL",
      no_worse ? "pass" : "FAIL");
  std::fflush(stdout);
  return pass;
}

// --forms: the criterion on every rig; exit 0 whether it passes or not (a measurement).
void FormAverages(const std::vector<std::string>& rigs, const std::vector<Msp25Config>& configs,
                  int first_seed, int seeds) {
  const Setting reference{"reference", 1e-9, 5, 16, true};
  constexpr int kNudges[] = {-2, -1, 0, 1, 2};
  std::printf(
      "| rig | channel | runs per form | libm: mean rms (min-max), LSB | false: mean rms (min-max), "
      "LSB | difference of the means | 2 standard errors | criterion | no worse |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  int passed = 0, figures = 0;  // the first criterion
  for (std::size_t r = 0; r < rigs.size(); ++r) {
    const Msp25Config& config = configs[r];
    const double lsb_x = 2.0 * config.transducers.displacement.range /
                         std::ldexp(1.0, config.transducers.displacement.bits);
    const double lsb_f =
        2.0 * config.transducers.force.range / std::ldexp(1.0, config.transducers.force.bits);
    FormRuns x, f;
    for (int seed = first_seed; seed < first_seed + seeds; ++seed) {
      const Eigen::VectorXd drive = RoadDrive(config, static_cast<std::uint64_t>(seed));
      const Msp25Trace ref = Play(config, reference, drive);
      for (const int k : kNudges) {
        const double rtol = config.solver.relative_tolerance * (1.0 + k * 1e-6);
        for (const bool libm : {true, false}) {
          const Setting s{"", rtol, config.solver.max_order, config.solver.spool_substeps, libm};
          const Msp25Trace t = Play(config, s, drive);
          const double ex =
              Compare(t.filtered_displacement_m, ref.filtered_displacement_m, lsb_x).rms;
          const double ef = Compare(t.filtered_force_n, ref.filtered_force_n, lsb_f).rms;
          (libm ? x.libm : x.own).push_back(ex);
          (libm ? f.libm : f.own).push_back(ef);
        }
      }
    }
    passed += ReportForms(rigs[r], "displacement", x, true) ? 1 : 0;
    ++figures;
    if (config.damper.present) {
      passed += ReportForms(rigs[r], "force", f, false) ? 1 : 0;
      ++figures;
    }
  }
  std::printf("\n%d of %d figures meet the criterion.\n", passed, figures);
}

// The integer after the option argv[*i] (advancing *i), at least `minimum`; false, with one line
// on stderr, if there is none.
template <typename T>
bool OptionValue(int argc, char** argv, int* i, T minimum, T* out) {
  const std::string option = argv[*i];
  const std::string value = *i + 1 < argc ? argv[++*i] : "";
  const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), *out);
  if (value.empty() || ec != std::errc() || end != value.data() + value.size() || *out < minimum) {
    std::fprintf(stderr, "rig_sim_accuracy: %s needs an integer >= %lld, got '%s'\n",
                 option.c_str(), static_cast<long long>(minimum), value.c_str());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> rigs;
  std::uint64_t seed = 1;
  bool forms = false;
  int seeds = 8, first_seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--forms") {
      forms = true;
    } else if (arg == "--seeds") {
      if (!OptionValue(argc, argv, &i, 2, &seeds)) return 2;
    } else if (arg == "--first-seed") {
      if (!OptionValue(argc, argv, &i, 0, &first_seed)) return 2;
    } else if (arg == "--seed") {
      if (!OptionValue<std::uint64_t>(argc, argv, &i, 0, &seed)) return 2;
    } else {
      rigs.push_back(arg);
    }
  }
  if (rigs.empty()) {
    rigs = {"msp25_bypass_closed", "msp25_bypass_open", "msp25_no_specimen", "msp25_lab"};
  }
  // Every rig read before anything is played: a bad one is one line, exit 2.
  std::vector<Msp25Config> configs;
  for (const std::string& name : rigs) {
    try {
      configs.push_back(rigloop::services::LoadRigConfig(
          name.ends_with(".yaml")
              ? name
              : std::string(RIGLOOP_SOURCE_DIR) + "/config/rigs/" + name + ".yaml"));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rig_sim_accuracy: %s\n", e.what());
      return 2;
    }
  }
  if (forms) {
    FormAverages(rigs, configs, first_seed, seeds);
    return 0;
  }
  const Setting reference{"reference (rtol 1e-9, order 5, 16 substeps, libm)", 1e-9, 5, 16, true};
  const std::vector<Setting> settings = {
      {"reference at 1e-10", 1e-10, 5, 16, true},
      {"order 4, 1 substep, libm", 0.0, 4, 1, true},
      // The scatter of a change that cannot change the accuracy: the tolerance moved by 1e-6 of
      // itself either way (the steps move by ~2e-7 of themselves, the loop's LSB flips move).
      {"order 4, 1 substep, libm, rtol 1.000001e-4", 1.000001e-4, 4, 1, true},
      {"order 4, 1 substep, libm, rtol 0.999999e-4", 0.999999e-4, 4, 1, true},
      {"order 4, 1 substep, rtol 1.000001e-4", 1.000001e-4, 4, 1},
      {"order 4, 1 substep, rtol 0.999999e-4", 0.999999e-4, 4, 1},
      {"order 5, 2 substeps", 0.0, 5, 2},
      {"order 5, 1 substep", 0.0, 5, 1},    {"order 4, 2 substeps", 0.0, 4, 2},
      {"order 4, 1 substep", 0.0, 4, 1},    {"order 3, 2 substeps", 0.0, 3, 2},
      {"order 3, 1 substep", 0.0, 3, 1},
  };
  std::printf(
      "| rig | setting | displacement rms / max (LSB) | force rms / max (LSB) | recorded "
      "displacement: samples off the reference's | steps per tick |\n|---|---|---|---|---|---|\n");
  for (std::size_t r = 0; r < rigs.size(); ++r) {
    const std::string& name = rigs[r];
    const Msp25Config& config = configs[r];
    const Eigen::VectorXd drive = RoadDrive(config, seed);
    const double lsb_x = 2.0 * config.transducers.displacement.range /
                         std::ldexp(1.0, config.transducers.displacement.bits);
    const double lsb_f =
        2.0 * config.transducers.force.range / std::ldexp(1.0, config.transducers.force.bits);
    const Msp25Trace ref = Play(config, reference, drive);
    // The rig's own controller ticks per output sample (4 on the bundled MSP25 rigs; the loader
    // refuses a controller rate that is not an integer multiple of the output rate).
    const long ratio = std::lround(config.rates.controller_hz / config.rates.output_hz);
    const auto ticks = static_cast<double>(drive.size() - 1) * static_cast<double>(ratio);
    for (const Setting& s : settings) {
      const Msp25Trace t = Play(config, s, drive);
      const Error ex = Compare(t.filtered_displacement_m, ref.filtered_displacement_m, lsb_x);
      const Error ef = Compare(t.filtered_force_n, ref.filtered_force_n, lsb_f);
      const Eigen::Index off =
          (t.response.displacement_m.array() != ref.response.displacement_m.array()).count();
      std::printf("| %s | %s | %.4f / %.3f | %.4f / %.3f | %ld of %ld | %.2f |\n", name.c_str(),
                  s.name, ex.rms, ex.max, ef.rms, ef.max, static_cast<long>(off),
                  static_cast<long>(drive.size()), static_cast<double>(t.solver.steps) / ticks);
      std::fflush(stdout);
    }
  }
  return 0;
}
