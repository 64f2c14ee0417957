// `rigloop reference`: synthesises a reference displacement profile (a road-like random profile
// or a logarithmic sine sweep, correction/reference_synthesis.hpp) within a rig's limits and writes it as a
// reference CSV (t, reference). The bundled config/references/road_profile_60s.csv is made by
//   rigloop reference --kind road --duration 60 --rate 1024 --seed 1
//       --out config/references/road_profile_60s.csv   (one command line)
#include <cmath>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "core/rig_limits.hpp"
#include "correction/drive_safety.hpp"
#include "correction/reference_synthesis.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/cli/commands.hpp"
#include "services/io/output_path.hpp"
#include "services/stop_signal.hpp"

namespace rigloop::services::cli {
namespace {

struct ReferenceCliOptions {
  std::string kind = "road";
  std::string out;
  correction::RoadReferenceOptions road;   // duration and rate serve both kinds
  correction::SweepReferenceOptions sweep;
  double stroke_m = core::RigLimits{}.stroke_m;
  double velocity_m_s = core::RigLimits{}.velocity_m_s;
};

// More samples than this are refused before synthesis (27 h at 1024 Hz; the synthesis holds a
// few copies of 8 bytes per sample): --duration 1e9 ended in std::bad_alloc, exit 1.
constexpr double kMaxReferenceSamples = 1e8;

std::string Number(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

// The options checked by their own names and values, before synthesis: the synthesis' own
// Validate() names its fields (duration_s, taper_s, fs/2), which a user of this command never sees.
void CheckReferenceOptions(const ReferenceCliOptions& o) {
  const auto positive = [](const char* option, double value, const char* unit) {
    if (!(value > 0) || !std::isfinite(value)) {
      throw std::invalid_argument(std::string(option) + " " + Number(value) +
                                  ": must be a finite number > 0 (" + unit + ")");
    }
  };
  const double rate = o.road.sample_rate_hz;
  const double duration = o.road.duration_s;
  positive("--rate", rate, "Hz");
  positive("--duration", duration, "s");
  if (duration * rate > kMaxReferenceSamples) {
    throw std::invalid_argument("--duration " + Number(duration) + " s at --rate " + Number(rate) +
                                " Hz is " + Number(duration * rate) + " samples, beyond the " +
                                Number(kMaxReferenceSamples) + " this command writes");
  }
  const double taper_s = o.kind == "road" ? o.road.taper_s : o.sweep.taper_s;
  if (!(duration > 2 * taper_s)) {
    throw std::invalid_argument("--duration " + Number(duration) + " s: must be longer than " +
                                Number(2 * taper_s) + " s (the profile fades in and out over " +
                                Number(taper_s) + " s at each end)");
  }
  positive("--stroke", o.stroke_m, "m");
  positive("--velocity", o.velocity_m_s, "m/s");
  const auto band = [rate](const char* low_option, double low, const char* high_option,
                           double high, bool low_may_be_zero) {
    if (!(low_may_be_zero ? low >= 0 : low > 0) || !std::isfinite(low)) {
      throw std::invalid_argument(std::string(low_option) + " " + Number(low) + ": must be a " +
                                  "finite number " + (low_may_be_zero ? ">= 0" : "> 0") + " (Hz)");
    }
    if (!(high > low && high < rate / 2)) {
      throw std::invalid_argument(std::string(high_option) + " " + Number(high) +
                                  ": must lie between " + low_option + " (" + Number(low) +
                                  " Hz) and half --rate (" + Number(rate / 2) + " Hz)");
    }
  };
  if (o.kind == "road") {
    band("--band-low", o.road.band_low_hz, "--band-high", o.road.band_high_hz, true);
    positive("--peak-displacement", o.road.peak_displacement_m, "m");
    positive("--peak-velocity", o.road.peak_velocity_m_s, "m/s");
    if (!(o.road.events_per_minute >= 0) || !std::isfinite(o.road.events_per_minute)) {
      throw std::invalid_argument("--events-per-minute " + Number(o.road.events_per_minute) +
                                  ": must be a finite number >= 0");
    }
  } else {
    band("--sweep-start", o.sweep.start_hz, "--sweep-end", o.sweep.end_hz, false);
    positive("--amplitude", o.sweep.amplitude_m, "m");
  }
}

int RunReference(const ReferenceCliOptions& o) {
  ExitAtOnceOnStop();  // nothing here polls a stop flag: SIGINT/SIGTERM end it at once
  if (o.kind != "road" && o.kind != "sweep") {
    throw std::invalid_argument("unknown reference kind '" + o.kind + "' (expected road or sweep)");
  }
  CheckReferenceOptions(o);
  io::RequireWritableFile("--out", o.out);
  core::RigLimits limits;
  limits.stroke_m = o.stroke_m;
  limits.velocity_m_s = o.velocity_m_s;
  std::string error;
  if (!limits.Validate(&error)) throw std::invalid_argument("limits: " + error);
  Eigen::VectorXd r;
  if (o.kind == "road") {
    if (o.road.peak_displacement_m > limits.stroke_m) {
      throw std::invalid_argument("--peak-displacement exceeds the stroke limit --stroke");
    }
    if (o.road.peak_velocity_m_s > limits.velocity_m_s) {
      throw std::invalid_argument("--peak-velocity exceeds the velocity limit --velocity");
    }
    r = correction::SynthesizeRoadReference(o.road);
  } else {
    correction::SweepReferenceOptions sweep = o.sweep;
    sweep.duration_s = o.road.duration_s;
    sweep.sample_rate_hz = o.road.sample_rate_hz;
    r = correction::SynthesizeSweepReference(sweep);
  }
  correction::RequireReferenceWithinLimits(r, o.road.sample_rate_hz, limits);
  WriteSignalCsv(o.out, o.road.sample_rate_hz, {"reference"}, {&r});
  const Eigen::Index n = r.size();
  const double peak_v = ((r.segment(2, n - 2) - r.segment(0, n - 2)) * (0.5 * o.road.sample_rate_hz))
                            .cwiseAbs()
                            .maxCoeff();
  // The result line on stdout, as simulate's and convert's (scripts read it); logs go to stderr.
  std::cout << "reference: " << n << " samples at " << o.road.sample_rate_hz << " Hz, peak "
            << r.cwiseAbs().maxCoeff() * 1e3 << " mm, rms "
            << r.norm() / std::sqrt(static_cast<double>(n)) * 1e3 << " mm, peak velocity "
            << peak_v << " m/s -> " << o.out << "\n";
  return 0;
}

}  // namespace

void RegisterReferenceCommand(CLI::App& root, CommandContext& context) {
  auto options = std::make_shared<ReferenceCliOptions>();
  CLI::App* cmd = root.add_subcommand(
      "reference",
      "Synthesise a reference displacement profile (road-like or a sine sweep) within rig limits");
  cmd->add_option("--kind", options->kind,
                  "Profile kind: road (random road profile with bumps) or sweep (logarithmic sine "
                  "sweep)")
      ->capture_default_str();
  cmd->add_option("--duration", options->road.duration_s, "Duration, s")->capture_default_str();
  cmd->add_option("--rate", options->road.sample_rate_hz, "Sample rate, Hz")->capture_default_str();
  cmd->add_option("--seed", options->road.seed, "road: random seed")
      ->check(SeedValidator())
      ->capture_default_str();
  cmd->add_option("--out", options->out, "Output CSV (t, reference)")->required();
  cmd->add_option("--peak-displacement", options->road.peak_displacement_m,
                  "road: peak displacement target, m")
      ->capture_default_str();
  cmd->add_option("--peak-velocity", options->road.peak_velocity_m_s, "road: peak velocity target, m/s")
      ->capture_default_str();
  cmd->add_option("--band-low", options->road.band_low_hz, "road: lower band edge, Hz")->capture_default_str();
  cmd->add_option("--band-high", options->road.band_high_hz, "road: upper band edge, Hz")
      ->capture_default_str();
  cmd->add_option("--events-per-minute", options->road.events_per_minute,
                  "road: bumps and potholes per minute")
      ->capture_default_str();
  cmd->add_option("--sweep-start", options->sweep.start_hz, "sweep: start frequency, Hz")
      ->capture_default_str();
  cmd->add_option("--sweep-end", options->sweep.end_hz, "sweep: end frequency, Hz")
      ->capture_default_str();
  cmd->add_option("--amplitude", options->sweep.amplitude_m, "sweep: amplitude, m")
      ->capture_default_str();
  cmd->add_option("--stroke", options->stroke_m, "Rig stroke limit (half stroke), m")
      ->capture_default_str();
  cmd->add_option("--velocity", options->velocity_m_s, "Rig velocity limit, m/s")
      ->capture_default_str();
  cmd->callback([options, &context] { context.exit_code = RunReference(*options); });
}

}  // namespace rigloop::services::cli
