// A study, not a benchmark and not run by CI: the drive correction of a road simulator's remote
// accelerations iterated on a nonlinear model M of the rig, with output-mismatch compensation
// (docs/correction.md, "A nonlinear model of the rig in the correction, measured"). At correction
// k, with the drive u_k played and y_k measured,
//   d_k = y_k - M(u_k),   u_{k+1} = S(u_k + δ),   δ solving M(S(u_k + δ)) = r - d_k,
// i.e. M(S(u_k + δ)) - M(S(u_k)) = r - y_k, S the per-channel MakeSafeDrive every played drive
// takes. δ is found by a multi-channel campaign on the model alone (the session with its learned
// G, from the campaign's identified model's inverse; every inner iteration one CVODE simulation
// of M, no rig replay) on the plant "δ -> M(S(u_k + δ)) - M(S(u_k))"; iteration 0 is that solve
// from rest (M(S(δ)) = r). No roll-back in the outer loop. M is a RoadSimulatorRig of the rig's
// config without transducer noise (noise_std 0, 32 bits), its parameters optionally wrong:
// seeded random factors uniform in [1 - p, 1 + p] on every vehicle and actuator parameter, or one
// systematic change, and optionally fitted to the identification run (--identify).
//
//   model_correction_study --rig two_post_halfcar.yaml --seed 43 [--config FILE]
//       [--corrections 5] [--inner 8] [--perturb P --perturb-seed S] [--systematic NAME]
//       [--band-high HZ] [--identify ITERATIONS]
// --identify: M's parameters fitted first (FittedParameters, Levenberg-Marquardt on the output
// error of every channel the rig records in the campaign's identification run), from the
// perturbed model.
// NAME: damper+20, damper-20, mass+10, mass-10, tyre+20, tyre-20, symmetric (every damper's
// compression slopes = its rebound ones). Prints one line per correction: each channel's e_rel
// (%), the mismatch ||d_k|| / ||r||, the drive's peak velocity and the inner solve. The reference
// is the one tests/campaign/multi_axis_campaign_test.cpp records (20 s, road drives of 25 mm peak
// and 0.3 m/s, at rest 1.5 s at each end, noise stream 999). Exit 1 when the rig or the safety
// pass refuses a drive (the line says which), 2 for bad arguments.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "correction/drive_safety.hpp"
#include "correction/error_metrics.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/multi_channel_session.hpp"
#include "correction/multi_channel_signals.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/campaign/vehicle_model.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"
#include "tests/support/vehicle_perturbation.hpp"

namespace rigloop::services {
namespace {

using testing::SourcePath;

// The response channels `names` of a plant's `samples` (every channel), in that order.
Eigen::MatrixXd Select(const rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& samples,
                       const std::vector<std::string>& names) {
  testing::RoadRecording all;
  for (const rig_sim::ResponseChannel& c : plant.response_channels()) all.names.push_back(c.name);
  all.samples = samples;
  return all.Columns(names);
}

void PerturbSystematically(rig_sim::RoadSimulatorConfig& c, const std::string& name) {
  const auto dampers = [&](double k) {
    for (auto* a : {&c.front, &c.rear}) {
      a->damper.rebound_low_n_s_m *= k;
      a->damper.rebound_high_n_s_m *= k;
      a->damper.compression_low_n_s_m *= k;
      a->damper.compression_high_n_s_m *= k;
    }
  };
  const auto masses = [&](double k) {
    c.body.sprung_mass_kg *= k;
    c.body.pitch_inertia_kg_m2 *= k;
    c.body.roll_inertia_kg_m2 *= k;
    c.front.unsprung_mass_kg *= k;
    c.rear.unsprung_mass_kg *= k;
  };
  const auto tyres = [&](double k) {
    c.front.tyre_stiffness_n_m *= k;
    c.rear.tyre_stiffness_n_m *= k;
  };
  if (name == "damper+20") {
    dampers(1.2);
  } else if (name == "damper-20") {
    dampers(0.8);
  } else if (name == "mass+10") {
    masses(1.1);
  } else if (name == "mass-10") {
    masses(0.9);
  } else if (name == "tyre+20") {
    tyres(1.2);
  } else if (name == "tyre-20") {
    tyres(0.8);
  } else if (name == "symmetric") {
    for (auto* a : {&c.front, &c.rear}) {
      a->damper.compression_low_n_s_m = a->damper.rebound_low_n_s_m;
      a->damper.compression_high_n_s_m = a->damper.rebound_high_n_s_m;
      a->damper.compression_knee_m_s = a->damper.rebound_knee_m_s;
    }
  } else {
    throw std::invalid_argument("--systematic " + name + ": unknown");
  }
}

// Fits the vehicle model's parameters (FitVehicleModel) from `start` to the identification run
// (drive, every channel measured) and prints each fitted parameter against the truth.
rig_sim::RoadSimulatorConfig Identify(const rig_sim::RoadSimulatorConfig& start,
                                      const rig_sim::RoadSimulatorConfig& truth,
                                      const Eigen::MatrixXd& drive, const Eigen::MatrixXd& measured,
                                      double fs, int max_iterations) {
  VehicleModelOptions options;
  options.fit_linearisations = max_iterations;
  const VehicleModelFit fit = FitVehicleModel(start, drive, measured, fs, options);
  std::cout << "identification: " << fit.report << ", " << fit.simulations
            << " simulations of the identification run\n";
  const rig_sim::RoadSimulatorConfig fitted = WithLogFactors(start, fit.log_factors);
  const std::vector<double> s = FittedVehicleValues(start), t = FittedVehicleValues(truth),
                            f = FittedVehicleValues(fitted);
  for (std::size_t j = 0; j < s.size(); ++j) {
    std::cout << "  " << fit.parameters[j] << ": start/truth " << s[j] / t[j] << ", fitted/truth "
              << f[j] / t[j] << "\n";
  }
  return fitted;
}

// Stops the identifying campaign once its model is chosen (before iteration 0 is played).
class StopAtModel final : public MultiChannelCampaignObserver {
 public:
  bool StopRequested() override { return true; }
};

std::string Arg(int argc, char** argv, const std::string& name, const std::string& fallback) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (argv[i] == name) return argv[i + 1];
  }
  return fallback;
}

constexpr const char* kUsage =
    "usage: model_correction_study [--rig FILE] [--seed N] [--config FILE] [--corrections N]\n"
    "    [--inner N] [--perturb P] [--perturb-seed S] [--systematic NAME] [--band-high HZ]\n"
    "    [--identify ITERATIONS]   (docs/correction.md, 'A nonlinear model of the rig in the\n"
    "    correction, measured')\n";

// Every argument is one of the options above followed by its value: anything else (a typo, a
// flag without its value) is refused before a simulation runs.
void RequireKnownOptions(int argc, char** argv) {
  static const std::set<std::string> kOptions = {
      "--rig",     "--seed",         "--config",     "--corrections", "--inner",
      "--perturb", "--perturb-seed", "--systematic", "--band-high",   "--identify"};
  for (int i = 1; i < argc; i += 2) {
    if (kOptions.count(argv[i]) == 0) {
      throw std::invalid_argument(std::string("unknown option '") + argv[i] +
                                  "' (--help lists them)");
    }
    if (i + 1 >= argc) throw std::invalid_argument(std::string(argv[i]) + " needs a value");
  }
}

int Run(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--help") {
    std::cout << kUsage;
    return 0;
  }
  RequireKnownOptions(argc, argv);
  const std::string rig_file = Arg(argc, argv, "--rig", "two_post_halfcar.yaml");
  const auto seed = static_cast<std::uint64_t>(std::stoull(Arg(argc, argv, "--seed", "43")));
  const int corrections = std::stoi(Arg(argc, argv, "--corrections", "5"));
  const int inner = std::stoi(Arg(argc, argv, "--inner", "8"));
  const double perturb = std::stod(Arg(argc, argv, "--perturb", "0"));
  const auto perturb_seed =
      static_cast<std::uint64_t>(std::stoull(Arg(argc, argv, "--perturb-seed", "1")));
  const std::string systematic = Arg(argc, argv, "--systematic", "");
  const std::string config_file = Arg(argc, argv, "--config", "");
  const double band_high = std::stod(Arg(argc, argv, "--band-high", "0"));
  const int identify_iterations = std::stoi(Arg(argc, argv, "--identify", "0"));

  const rig_sim::RoadSimulatorConfig rig_config =
      LoadRoadRigConfig(SourcePath("config/rigs/" + rig_file));
  rig_sim::RoadSimulatorRig rig(rig_config);
  MultiChannelCampaignSettings settings;
  if (!config_file.empty()) {
    std::ifstream in(SourcePath("config/campaigns/" + config_file));
    std::stringstream text;
    text << in.rdbuf();
    settings = ParseMultiChannelCampaignConfig(text.str(), config_file).settings;
  }
  if (settings.controlled.empty()) {
    for (const rig_sim::Corner& c : rig_sim::CornersOf(rig_config))
      settings.controlled.push_back("body." + c.name + ".acceleration");
  }
  if (band_high > 0) settings.inverse.band_high_hz = band_high;
  const double fs = rig.sample_rate_hz();
  UnitsOfChannels(settings.controlled, rig.response_channels());  // throws naming a missing one

  rig_sim::RoadSimulatorConfig model_config = NoiseFreeModel(rig_config);
  if (perturb > 0) testing::PerturbRandomly(model_config, perturb, perturb_seed);
  if (!systematic.empty()) PerturbSystematically(model_config, systematic);
  if (identify_iterations > 0) {
    // The campaign's identification drive, played as the campaign plays it (noise stream
    // noise_seed * 1000: the same record), every channel kept.
    correction::ExcitationOptions e = settings.excitation;
    e.sample_rate_hz = fs;
    std::vector<correction::DriveChannelLimits> limits;
    for (const rig_sim::DriveChannel& d : rig.drive_channels())
      limits.push_back({d.name, d.limits});
    const Eigen::MatrixXd id_drive =
        correction::GenerateMultiChannelExcitation(e, limits, settings.correction.safety,
                                                   settings.excitation_shape)
            .drive_m;
    const Eigen::MatrixXd id_measured =
        rig.Play(id_drive, fs, {settings.noise_seed * 1000}).samples;
    model_config = Identify(model_config, NoiseFreeModel(rig_config), id_drive, id_measured, fs,
                            identify_iterations);
  }
  rig_sim::RoadSimulatorRig model(model_config);

  // multi_axis_campaign_test's references: 20 s, a road per actuator (25 mm, 0.3 m/s).
  testing::RoadRecordingOptions recording;
  recording.duration_s = 20.0;
  recording.first_seed = seed;
  recording.peak_displacement_m = 0.025;
  const Eigen::MatrixXd reference =
      testing::RecordRoads(rig, recording).Columns(settings.controlled);
  std::vector<correction::DriveChannelLimits> drives;
  for (const rig_sim::DriveChannel& d : rig.drive_channels()) drives.push_back({d.name, d.limits});
  const correction::EvaluationWindow window = correction::RequireUsableMultiChannelReference(
      reference, fs, drives, settings.controlled, settings.correction);

  // The identified model (the campaign's identification run on the rig): the inner session's
  // inverse.
  StopAtModel stop;
  MultiChannelCampaignSettings identify = settings;
  const MultiChannelCampaignResult identified =
      RunMultiChannelCampaign(rig, reference, fs, identify, &stop);
  std::cout << "rig " << rig_file << ", reference seed " << seed << ", model " << identified.model
            << " (" << identified.convergence_check.message << ")"
            << ", M perturbed " << perturb << " (seed " << perturb_seed << ")"
            << (systematic.empty() ? "" : ", systematic " + systematic) << ", inner " << inner
            << ", band " << settings.inverse.band_high_hz << " Hz\n";

  MultiChannelCampaignSettings inner_settings = settings;
  inner_settings.correction.max_iterations = inner;
  inner_settings.correction.tolerance_percent = 0.0;

  const Eigen::Index n = reference.rows();
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(drives.size()));
  Eigen::MatrixXd error = reference;  // r - y at rest: the rest response is zero
  int replays = 1;                    // the identification run (iteration 0 is replay 2)
  for (int k = 0; k <= corrections; ++k) {
    ModelChangePlant change(model, u, drives, settings.correction.safety);
    const MultiChannelCampaignResult solve =
        RunMultiChannelCampaignWithModel(change, error, fs, *identified.model_data, inner_settings);
    if (solve.final_drive_m.rows() != n) {
      std::cout << "iteration " << k << ": the solve on the model kept no drive: " << solve.message
                << "\n";
      return 1;
    }
    std::string note;
    Eigen::MatrixXd next;
    try {
      next = MakeSafeDrives(u + solve.final_drive_m, fs, drives, settings.correction.safety, &note);
    } catch (const std::invalid_argument& e) {
      std::cout << "iteration " << k << ": refused by MakeSafeDrive: " << e.what() << "\n";
      return 1;
    }
    Eigen::MatrixXd y;
    try {
      y = Select(
          rig,
          rig.Play(next, fs, {settings.noise_seed * 1000 + static_cast<std::uint64_t>(k) + 1})
              .samples,
          settings.controlled);
    } catch (const std::invalid_argument& e) {
      std::cout << "iteration " << k << ": the rig refused: " << e.what() << "\n";
      return 1;
    }
    ++replays;
    u = next;
    error = reference - y;
    // The model's prediction of this replay and the mismatch d = y - M(u).
    const Eigen::MatrixXd predicted =
        Select(model, model.Play(u, fs, {0}).samples, settings.controlled);
    const correction::ChannelMetrics m =
        correction::ComputeChannelMetrics(reference, y, u, window, settings.controlled);
    const correction::ChannelMetrics mismatch = correction::ComputeChannelMetrics(
        reference, reference - (y - predicted), u, window, settings.controlled);
    std::cout << "iteration " << k << " (replay " << replays << "): e_rel";
    for (double e : m.rel_rms_error_percent) std::cout << " " << e;
    std::cout << " %, worst " << m.WorstPercent() << " %; mismatch |d|/|r|";
    for (double e : mismatch.rel_rms_error_percent) std::cout << " " << e;
    const double peak_velocity =
        ((u.bottomRows(n - 1) - u.topRows(n - 1)) * fs).cwiseAbs().maxCoeff();
    std::cout << " %; drive peak velocity " << peak_velocity << " m/s";
    std::cout << "; inner: " << solve.iterations.size() << " model runs, best inner e_rel "
              << solve.final_worst_percent << " % of |r - y_prev| (" << solve.message << ")"
              << (note.empty() ? "" : "; " + note) << std::endl;
  }
  return 0;
}

}  // namespace
}  // namespace rigloop::services

int main(int argc, char** argv) {
  try {
    return rigloop::services::Run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "model_correction_study: error: " << e.what() << "\n";
    return 2;
  }
}
