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
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/levenberg_marquardt.hpp"
#include "correction/drive_safety.hpp"
#include "correction/error_metrics.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/multi_channel_session.hpp"
#include "correction/multi_channel_signals.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "services/campaign/multi_channel_model_file.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/config/road_rig_config.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/test_paths.hpp"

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

// The model M: the rig's config without transducer noise and quantisation, its parameters
// optionally wrong.
rig_sim::RoadSimulatorConfig NoiseFree(rig_sim::RoadSimulatorConfig c) {
  auto& t = c.actuator.transducers;
  t.displacement.noise_std = 0.0;
  t.displacement.bits = 32;
  t.force.noise_std = 0.0;
  t.force.bits = 32;
  for (auto* a : {&c.accelerometers.body, &c.accelerometers.wheel}) {
    a->noise_std = 0.0;
    a->bits = 32;
  }
  return c;
}

// Every vehicle and actuator parameter (not the controller, the geometry of the actuator's
// bore and stroke, the transducers or the limits: a lab knows those) times its own factor,
// uniform in [1 - p, 1 + p], drawn in a fixed order from `seed`. The friction's static force
// keeps its ratio to the Coulomb force (one factor), as Validate requires F_S >= F_C.
void PerturbRandomly(rig_sim::RoadSimulatorConfig& c, double p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(1.0 - p, 1.0 + p);
  const auto f = [&](double& x) { x *= u(rng); };
  f(c.body.sprung_mass_kg);
  f(c.body.pitch_inertia_kg_m2);
  f(c.body.roll_inertia_kg_m2);
  for (auto* a : {&c.front, &c.rear}) {
    f(a->unsprung_mass_kg);
    f(a->spring_n_m);
    f(a->tyre_stiffness_n_m);
    f(a->tyre_damping_n_s_m);
    f(a->anti_roll_bar_n_m);
    f(a->damper.rebound_low_n_s_m);
    f(a->damper.rebound_high_n_s_m);
    f(a->damper.rebound_knee_m_s);
    f(a->damper.compression_low_n_s_m);
    f(a->damper.compression_high_n_s_m);
    f(a->damper.compression_knee_m_s);
    f(a->damper.blend_velocity_m_s);
  }
  auto& a = c.actuator;
  f(a.actuator.moving_mass_kg);
  f(a.actuator.dead_volume_m3);
  f(a.oil.bulk_modulus_pa);
  f(a.valve.rated_flow_m3_s);
  f(a.valve.natural_frequency_hz);
  f(a.valve.damping_ratio);
  f(a.valve.underlap);
  f(a.leakage.cross_piston_m3_s_pa);
  const double friction = u(rng);
  a.friction.coulomb_n *= friction;
  a.friction.static_n *= friction;
  f(a.friction.viscous_n_s_m);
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

// The parameters the identification fits (the vehicle's and the actuators' most likely to be
// wrong and seen by the body accelerations), as factors on the starting model, by their YAML keys.
std::vector<std::pair<std::string, double*>> FittedParameters(rig_sim::RoadSimulatorConfig& c) {
  std::vector<std::pair<std::string, double*>> p = {
      {"body.sprung_mass_kg", &c.body.sprung_mass_kg},
      {"body.pitch_inertia_kg_m2", &c.body.pitch_inertia_kg_m2}};
  for (auto [name, a] : {std::pair{"front", &c.front}, std::pair{"rear", &c.rear}}) {
    const std::string k = name;
    p.push_back({k + ".unsprung_mass_kg", &a->unsprung_mass_kg});
    p.push_back({k + ".spring_n_m", &a->spring_n_m});
    p.push_back({k + ".tyre_stiffness_n_m", &a->tyre_stiffness_n_m});
    p.push_back({k + ".damper.rebound_low_n_s_m", &a->damper.rebound_low_n_s_m});
    p.push_back({k + ".damper.rebound_high_n_s_m", &a->damper.rebound_high_n_s_m});
    p.push_back({k + ".damper.compression_low_n_s_m", &a->damper.compression_low_n_s_m});
    p.push_back({k + ".damper.compression_high_n_s_m", &a->damper.compression_high_n_s_m});
  }
  if (c.layout == rig_sim::VehicleLayout::kFullCar) {
    p.push_back({"body.roll_inertia_kg_m2", &c.body.roll_inertia_kg_m2});
  }
  p.push_back({"actuator.valve.rated_flow_m3_s", &c.actuator.valve.rated_flow_m3_s});
  p.push_back({"actuator.oil.bulk_modulus_pa", &c.actuator.oil.bulk_modulus_pa});
  p.push_back({"actuator.actuator.moving_mass_kg", &c.actuator.actuator.moving_mass_kg});
  return p;
}

// Output error of the model on the identification run: r = (y_measured - M_x(u)) / rms(y) per
// response channel (every channel the rig records), x the log factors on FittedParameters of the
// starting model; F = r' r / N. Jacobian by forward differences of 1 % in x.
class IdentificationProblem final : public core::LevenbergMarquardtProblem {
 public:
  IdentificationProblem(rig_sim::RoadSimulatorConfig start, Eigen::MatrixXd drive,
                        Eigen::MatrixXd measured, double fs)
      : start_(std::move(start)),
        drive_(std::move(drive)),
        measured_(std::move(measured)),
        fs_(fs) {
    scale_ = (measured_.colwise().squaredNorm() / static_cast<double>(measured_.rows()))
                 .cwiseSqrt()
                 .cwiseInverse();
  }
  Eigen::Index size() { return static_cast<Eigen::Index>(FittedParameters(start_).size()); }
  rig_sim::RoadSimulatorConfig ConfigAt(const Eigen::VectorXd& x) const {
    rig_sim::RoadSimulatorConfig c = start_;
    const auto p = FittedParameters(c);
    for (std::size_t j = 0; j < p.size(); ++j)
      *p[j].second *= std::exp(x[static_cast<Eigen::Index>(j)]);
    return c;
  }
  bool Evaluate(const Eigen::VectorXd& x, double* cost) override {
    if (!Residual(x, &last_)) return false;
    ++simulations_;
    *cost = last_.squaredNorm() / static_cast<double>(last_.size());
    return true;
  }
  void Accept(const Eigen::VectorXd&) override { current_ = last_; }
  void Linearize(const Eigen::VectorXd& x, core::GaussNewtonModel* model) override {
    const double h = 0.01;
    Eigen::MatrixXd j(current_.size(), x.size());
    for (Eigen::Index k = 0; k < x.size(); ++k) {
      Eigen::VectorXd xk = x;
      xk[k] += h;
      Eigen::VectorXd rk;
      if (!Residual(xk, &rk)) {
        xk[k] -= 2 * h;
        if (!Residual(xk, &rk)) throw std::runtime_error("identification: no Jacobian column");
        j.col(k) = (current_ - rk) / h;
      } else {
        j.col(k) = (rk - current_) / h;
      }
      ++simulations_;
    }
    const double n = static_cast<double>(current_.size());
    model->jtj = j.transpose() * j;
    model->jtr = j.transpose() * current_;
    model->scale = 1.0 / n;
  }
  int simulations() const { return simulations_; }

 private:
  bool Residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) const {
    rig_sim::RoadSimulatorConfig c = ConfigAt(x);
    std::string error;
    if (!c.Validate(&error)) return false;
    rig_sim::RoadSimulatorRig model(c);
    Eigen::MatrixXd y;
    try {
      y = model.Play(drive_, fs_, {0}).samples;
    } catch (const std::exception&) {
      return false;
    }
    const Eigen::MatrixXd e = (measured_ - y) * scale_.asDiagonal();
    *r = Eigen::Map<const Eigen::VectorXd>(e.data(), e.size());
    return r->allFinite();
  }

  rig_sim::RoadSimulatorConfig start_;
  Eigen::MatrixXd drive_, measured_;
  double fs_;
  Eigen::VectorXd scale_;
  Eigen::VectorXd last_, current_;
  int simulations_ = 0;
};

// Fits FittedParameters of `start` to the identification run (drive, every channel measured).
rig_sim::RoadSimulatorConfig Identify(const rig_sim::RoadSimulatorConfig& start,
                                      const rig_sim::RoadSimulatorConfig& truth,
                                      const Eigen::MatrixXd& drive, const Eigen::MatrixXd& measured,
                                      double fs, int max_iterations) {
  IdentificationProblem problem(start, drive, measured, fs);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(problem.size());
  core::LevenbergMarquardtOptions o;
  o.max_iterations = max_iterations;
  o.iteration_unit = core::IterationUnit::kLinearization;
  o.initial_damping = 1e-2;
  o.function_tolerance = 1e-4;
  const core::LevenbergMarquardtSummary s = core::MinimizeLevenbergMarquardt(o, problem, &x);
  std::cout << "identification: " << s.BriefReport() << ", " << problem.simulations()
            << " simulations of the identification run\n";
  rig_sim::RoadSimulatorConfig fitted = problem.ConfigAt(x);
  rig_sim::RoadSimulatorConfig s0 = start, t0 = truth;
  const auto ps = FittedParameters(s0), pt = FittedParameters(t0), pf = FittedParameters(fitted);
  for (std::size_t j = 0; j < ps.size(); ++j) {
    std::cout << "  " << ps[j].first << ": start/truth " << *ps[j].second / *pt[j].second
              << ", fitted/truth " << *pf[j].second / *pt[j].second << "\n";
  }
  return fitted;
}

// Every column of a drive through MakeSafeDrive, as every played drive; empty when a column is
// refused (*why says which).
Eigen::MatrixXd SafeDrive(const Eigen::MatrixXd& drive, double fs,
                          const std::vector<correction::DriveChannelLimits>& limits,
                          const correction::DriveSafetyOptions& safety, std::string* why) {
  Eigen::MatrixXd out = drive;
  for (std::size_t c = 0; c < limits.size(); ++c) {
    const auto col = static_cast<Eigen::Index>(c);
    const correction::SafeDrive safe =
        correction::MakeSafeDrive(drive.col(col), fs, limits[c].limits, safety);
    if (safe.refused) {
      *why = limits[c].name + ": " + safe.message;
      return {};
    }
    if (safe.clipped) *why += limits[c].name + " clipped; ";
    out.col(col) = safe.drive_m;
  }
  return out;
}

// The plant "δ -> M(S(base + δ)) - M(S(base))", every response channel, S the safety pass every
// played drive takes: the change a drive change makes on the model along the base trajectory,
// for the drive as it would be played. A drive S refuses is refused here too (the inner
// campaign then ends refused with its best δ kept).
class ChangeOnModel final : public rig_sim::MultiChannelPlant {
 public:
  ChangeOnModel(rig_sim::RoadSimulatorRig& model, Eigen::MatrixXd base,
                std::vector<correction::DriveChannelLimits> limits,
                correction::DriveSafetyOptions safety)
      : model_(model), base_(std::move(base)), limits_(std::move(limits)), safety_(safety) {
    base_response_ = model_.Play(Safe(base_), model_.sample_rate_hz(), {0}).samples;
  }
  const std::string& rig_id() const override { return model_.rig_id(); }
  double sample_rate_hz() const override { return model_.sample_rate_hz(); }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override {
    return model_.drive_channels();
  }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return model_.response_channels();
  }
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override {
    if (drives.rows() != base_.rows() || drives.cols() != base_.cols())
      throw std::invalid_argument("drive refused: not the base drive's shape");
    rig_sim::MultiChannelResponse r = model_.Play(Safe(base_ + drives), sample_rate_hz, options);
    r.samples -= base_response_;
    return r;
  }
  Eigen::MatrixXd Safe(const Eigen::MatrixXd& drive) const {
    std::string why;
    Eigen::MatrixXd safe = SafeDrive(drive, model_.sample_rate_hz(), limits_, safety_, &why);
    if (safe.size() == 0) throw std::invalid_argument("drive refused: " + why);
    return safe;
  }

 private:
  rig_sim::RoadSimulatorRig& model_;
  Eigen::MatrixXd base_;
  std::vector<correction::DriveChannelLimits> limits_;
  correction::DriveSafetyOptions safety_;
  Eigen::MatrixXd base_response_;
};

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

  rig_sim::RoadSimulatorConfig model_config = NoiseFree(rig_config);
  if (perturb > 0) PerturbRandomly(model_config, perturb, perturb_seed);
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
    model_config = Identify(model_config, NoiseFree(rig_config), id_drive, id_measured, fs,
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
    ChangeOnModel change(model, u, drives, settings.correction.safety);
    const MultiChannelCampaignResult solve =
        RunMultiChannelCampaignWithModel(change, error, fs, *identified.model_data, inner_settings);
    if (solve.final_drive_m.rows() != n) {
      std::cout << "iteration " << k << ": the solve on the model kept no drive: " << solve.message
                << "\n";
      return 1;
    }
    std::string note;
    const Eigen::MatrixXd next =
        SafeDrive(u + solve.final_drive_m, fs, drives, settings.correction.safety, &note);
    if (next.size() == 0) {
      std::cout << "iteration " << k << ": refused by MakeSafeDrive: " << note << "\n";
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
