// `rigloop reference`: synthesises a reference displacement profile (a road-like random profile
// or a logarithmic sine sweep, correction/reference_synthesis.hpp) within a rig's limits and writes it as a
// reference CSV (t, reference). The bundled config/references/road_profile_60s.csv is made by
//   rigloop reference --kind road --duration 60 --rate 1024 --seed 1
//       --out config/references/road_profile_60s.csv   (one command line)
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "core/rig_limits.hpp"
#include "correction/drive_safety.hpp"
#include "correction/reference_synthesis.hpp"
#include "services/campaign/reference_csv.hpp"
#include "services/cli/commands.hpp"
#include "services/io/output_path.hpp"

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

int RunReference(const ReferenceCliOptions& o) {
  if (o.kind != "road" && o.kind != "sweep") {
    throw std::invalid_argument("unknown reference kind '" + o.kind + "' (expected road or sweep)");
  }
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
  std::cerr << "reference: " << n << " samples at " << o.road.sample_rate_hz << " Hz, peak "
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
  cmd->add_option("--seed", options->road.seed, "road: random seed")->capture_default_str();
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
