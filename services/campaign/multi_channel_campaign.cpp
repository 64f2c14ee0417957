#include "services/campaign/multi_channel_campaign.hpp"

#include <cmath>
#include <complex>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/drive_check.hpp"
#include "core/state_space_pem.hpp"
#include "correction/drive_safety.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_excitation.hpp"
#include "correction/spectral.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/multi_channel_model_file.hpp"

namespace rigloop::services {
namespace {

// The columns of `samples` named by `names`, in that order, out of the plant's channels.
std::vector<Eigen::Index> ColumnsOf(const std::vector<std::string>& names,
                                    const std::vector<rig_sim::ResponseChannel>& channels) {
  std::vector<Eigen::Index> columns;
  for (const std::string& name : names) {
    Eigen::Index found = -1;
    for (std::size_t i = 0; i < channels.size(); ++i) {
      if (channels[i].name == name) found = static_cast<Eigen::Index>(i);
    }
    if (found < 0) {
      std::string known;
      for (const auto& c : channels) known += (known.empty() ? "" : ", ") + c.name;
      throw std::invalid_argument("multi-channel campaign: the rig has no response channel '" +
                                  name + "' (it has " + known + ")");
    }
    columns.push_back(found);
  }
  return columns;
}

Eigen::MatrixXd Select(const Eigen::MatrixXd& samples, const std::vector<Eigen::Index>& columns) {
  Eigen::MatrixXd out(samples.rows(), static_cast<Eigen::Index>(columns.size()));
  for (std::size_t i = 0; i < columns.size(); ++i)
    out.col(static_cast<Eigen::Index>(i)) = samples.col(columns[i]);
  return out;
}

// Plays on the plant and checks the answer's shape: every response channel.
Eigen::MatrixXd PlayAll(rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& drive,
                        std::uint64_t stream) {
  rig_sim::PlayOptions options;
  options.noise_stream = stream;
  const rig_sim::MultiChannelResponse response = plant.Play(drive, plant.sample_rate_hz(), options);
  if (response.samples.rows() != drive.rows() ||
      response.samples.cols() != static_cast<Eigen::Index>(plant.response_channels().size())) {
    throw std::runtime_error("multi-channel campaign: the rig answered " +
                             std::to_string(response.samples.rows()) + " x " +
                             std::to_string(response.samples.cols()) + " samples for a drive of " +
                             std::to_string(drive.rows()) + " samples");
  }
  return response.samples;
}

// The same, the channels `columns` of it.
Eigen::MatrixXd Play(rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& drive,
                     std::uint64_t stream, const std::vector<Eigen::Index>& columns) {
  return Select(PlayAll(plant, drive, stream), columns);
}

// Every column low-passed (zero-phase raised-cosine mask: 1 up to 0.75 cut_hz, 0 beyond cut_hz,
// on a zero-padded FFT) and every `decimation`-th sample kept.
Eigen::MatrixXd Decimate(const Eigen::MatrixXd& x, double fs, double cut_hz, int decimation) {
  const Eigen::Index n = x.rows();
  const Eigen::Index m = correction::FastFftLength(2 * n);
  Eigen::VectorXd f(m / 2 + 1);
  for (Eigen::Index k = 0; k < f.size(); ++k)
    f[k] = fs * static_cast<double>(k) / static_cast<double>(m);
  const Eigen::VectorXcd h =
      correction::CosineBandMask(f, 0.0, 0.75 * cut_hz, 0.25 * cut_hz).cast<std::complex<double>>();
  const Eigen::Index rows = (n + decimation - 1) / decimation;
  Eigen::MatrixXd out(rows, x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    const Eigen::VectorXd low = correction::FilterOnGrid(x.col(c), h, m);
    for (Eigen::Index i = 0; i < rows; ++i) out(i, c) = low[i * decimation];
  }
  return out;
}

}  // namespace

std::vector<std::string> UnitsOfChannels(const std::vector<std::string>& names,
                                         const std::vector<rig_sim::ResponseChannel>& channels) {
  std::vector<std::string> units;
  for (const Eigen::Index c : ColumnsOf(names, channels)) {
    units.push_back(rig_sim::UnitOf(channels[static_cast<std::size_t>(c)].quantity));
  }
  return units;
}

std::string ToString(MultiChannelMethod method) {
  switch (method) {
    case MultiChannelMethod::kFrf:
      return "frf";
    case MultiChannelMethod::kSubspace:
      return "ss";
    case MultiChannelMethod::kPem:
      return "ssest";
  }
  return "unknown";
}

MultiChannelMethod MultiChannelMethodFromString(const std::string& name) {
  for (MultiChannelMethod m :
       {MultiChannelMethod::kFrf, MultiChannelMethod::kSubspace, MultiChannelMethod::kPem}) {
    if (ToString(m) == name) return m;
  }
  throw std::invalid_argument("unknown multi-channel method '" + name +
                              "' (expected frf, ss or ssest)");
}

bool MultiChannelCampaignSettings::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (controlled.empty()) return fail("controlled: no controlled channels named");
  if (method != MultiChannelMethod::kFrf && orders.empty())
    return fail("orders: no state-space order given");
  for (Eigen::Index order : orders) {
    if (order < 0) return fail("orders must be >= 0");
  }
  if (!(coherence_threshold > 0 && coherence_threshold < 1)) {
    return fail("coherence_threshold must lie in (0, 1)");
  }
  std::string why;
  if (!excitation_shape.Validate(&why)) return fail("excitation_shape: " + why);
  if (trajectory == MultiChannelTrajectory::kSuperposed &&
      !(trajectory_level_m > 0 && std::isfinite(trajectory_level_m))) {
    return fail("trajectory_level_m must be > 0");
  }
  if (!(low_band_hz >= 0 && std::isfinite(low_band_hz))) return fail("low_band_hz must be >= 0");
  if (low_band_hz > 0 && low_band_decimation < 2) return fail("low_band_decimation must be >= 2");
  if (low_band_hz > 0 && method != MultiChannelMethod::kFrf && low_band_orders.empty())
    return fail("low_band_orders: no state-space order given");
  for (Eigen::Index order : low_band_orders) {
    if (order < 0) return fail("low_band_orders must be >= 0");
  }
  if (!welch.Validate(&why)) return fail("welch: " + why);
  if (!vehicle_model.Validate(&why)) return fail("correction." + why);
  if (vehicle_model.model == CorrectionModel::kNonlinear &&
      trajectory == MultiChannelTrajectory::kSuperposed) {
    return fail("correction.model nonlinear does not fit around the trajectory (trajectory rest)");
  }
  if (!correction.Validate(&why)) return fail("correction: " + why);
  return true;
}

std::string ToString(MultiChannelTrajectory trajectory) {
  return trajectory == MultiChannelTrajectory::kSuperposed ? "superposed" : "rest";
}

MultiChannelTrajectory MultiChannelTrajectoryFromString(const std::string& name) {
  if (name == "rest") return MultiChannelTrajectory::kRest;
  if (name == "superposed") return MultiChannelTrajectory::kSuperposed;
  throw std::invalid_argument("unknown multi-channel trajectory '" + name +
                              "' (expected rest or superposed)");
}

namespace {

// The campaign from the start (resume == nullptr) or from a resume point.
// The iterations and the best iteration's drive and errors of a session's state into `result`.
void TakeRecord(const correction::MultiChannelSessionState& state,
                MultiChannelCampaignResult& result) {
  result.iterations = state.history;
  result.final_percent = state.best_channel_percent;
  result.final_worst_percent = state.best_error_percent;
  result.final_drive_m = state.best_drive_m;
}

MultiChannelCampaignResult Run(rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference,
                               double reference_rate_hz,
                               const MultiChannelCampaignSettings& settings,
                               MultiChannelCampaignObserver* observer,
                               const MultiChannelResumePoint* resume,
                               const MultiChannelModel* given) {
  if (resume != nullptr && resume->model) given = resume->model.get();
  std::string error;
  if (!settings.Validate(&error)) throw std::invalid_argument("multi-channel campaign: " + error);
  const double fs = plant.sample_rate_hz();
  if (!core::SameSampleRate(reference_rate_hz, fs)) {
    std::ostringstream out;
    out << "reference refused: it is at " << reference_rate_hz << " Hz, the rig runs at " << fs
        << " Hz";
    throw std::invalid_argument(out.str());
  }
  if (settings.low_band_hz > 0 && settings.method != MultiChannelMethod::kFrf &&
      !(settings.low_band_hz < fs / (2.0 * settings.low_band_decimation))) {
    std::ostringstream out;
    out << "multi-channel campaign: low_band_hz " << settings.low_band_hz
        << " Hz is not below the decimated rate's Nyquist frequency "
        << fs / (2.0 * settings.low_band_decimation) << " Hz (" << fs << " Hz / "
        << settings.low_band_decimation << " / 2)";
    throw std::invalid_argument(out.str());
  }
  // The inverse's band at the rig's rate, before the identification run (the command line checks
  // it too; a corrector node's request reaches here without that check).
  if (std::string why; !settings.inverse.Validate(fs, &why)) {
    throw std::invalid_argument("multi-channel campaign: inverse: " + why);
  }
  // The identification run within the single-channel campaign's bound (campaign.hpp), here for
  // the same reason; a given model or a resume point plays none.
  if (given == nullptr && resume == nullptr &&
      settings.excitation.duration_s > kMaxIdentificationDuration_s) {
    std::ostringstream out;
    out << "multi-channel campaign: identification.duration_s is " << settings.excitation.duration_s
        << " s; at most " << kMaxIdentificationDuration_s << " s";
    throw std::invalid_argument(out.str());
  }
  const std::vector<Eigen::Index> columns =
      ColumnsOf(settings.controlled, plant.response_channels());
  std::vector<correction::DriveChannelLimits> drives;
  std::vector<std::string> drive_names;
  for (const rig_sim::DriveChannel& d : plant.drive_channels()) {
    drives.push_back({d.name, d.limits});
    drive_names.push_back(d.name);
  }
  correction::RequireUsableMultiChannelReference(reference, fs, drives, settings.controlled,
                                                 settings.correction);
  const std::vector<std::string> controlled_units =
      UnitsOfChannels(settings.controlled, plant.response_channels());
  if (given != nullptr) {
    RequireModelFits(*given, "the given model", fs, drive_names, settings.controlled,
                     controlled_units, settings.method);
  }
  // correction.model nonlinear: the vehicle model must stand for this rig, and its fit needs the
  // identification run (none with a given model), all before anything is played.
  const bool nonlinear = settings.vehicle_model.model == CorrectionModel::kNonlinear;
  const VehicleModelOptions& vm = settings.vehicle_model;
  const std::string vm_source = "vehicle model" + (vm.file.empty() ? "" : " " + vm.file);
  const bool vehicle_fitted = nonlinear && vm.fit_linearisations > 0;
  if (nonlinear) {
    rig_sim::RoadSimulatorRig check_model(NoiseFreeModel(*vm.start));
    RequireVehicleModelFits(check_model, plant, vm_source);
    if (vehicle_fitted && given != nullptr && (resume == nullptr || !resume->vehicle_fit)) {
      throw std::invalid_argument(
          "multi-channel campaign: correction.vehicle_model.fit_linearisations " +
          std::to_string(vm.fit_linearisations) +
          " fits the vehicle model to the identification run, and a given model has none (set "
          "it to 0 to correct on the vehicle model as given)");
    }
    if (vehicle_fitted && resume != nullptr && !resume->vehicle_fit) {
      throw std::invalid_argument(
          "resume refused: the vehicle model's fit is not recorded (vehicle_model_fit.txt)");
    }
  }
  correction::ExcitationOptions excitation = settings.excitation;
  excitation.sample_rate_hz = fs;
  // Not generated (nor played) with a given model.
  const correction::MultiChannelExcitation id_drive =
      given != nullptr ? correction::MultiChannelExcitation{}
                       : correction::GenerateMultiChannelExcitation(
                             excitation, drives, settings.correction.safety,
                             settings.excitation_shape);

  // The H1 of the identification run (and, fitted around the trajectory, of iteration 0's change)
  // needs one Welch segment: a shorter record is bad input, refused before anything is played
  // (EstimateFrfMatrixH1 would refuse it only after the run).
  const Eigen::Index segment = settings.welch.segment_length;
  if (given == nullptr && id_drive.drive_m.rows() < segment) {
    std::ostringstream out;
    out << "multi-channel campaign: frf.segment_length " << segment
        << " samples is longer than the identification run's " << id_drive.drive_m.rows()
        << " samples (identification.duration_s " << settings.excitation.duration_s << " s at "
        << fs << " Hz)";
    throw std::invalid_argument(out.str());
  }
  if (given == nullptr && settings.trajectory == MultiChannelTrajectory::kSuperposed &&
      reference.rows() < segment) {
    std::ostringstream out;
    out << "multi-channel campaign: frf.segment_length " << segment
        << " samples is longer than the reference's " << reference.rows()
        << " samples (identification.trajectory superposed fits iteration 0's change)";
    throw std::invalid_argument(out.str());
  }

  // A fit that cannot start: M must simulate the start of the identification run it is fitted to.
  if (vehicle_fitted && given == nullptr && resume == nullptr) {
    RequireVehicleModelSimulates(NoiseFreeModel(*vm.start), id_drive.drive_m, fs, vm, vm_source);
  }

  MultiChannelCampaignResult result;
  result.controlled = settings.controlled;
  result.model_given = given != nullptr;
  // A saved session must be this campaign's.
  const auto require_state = [&](const correction::MultiChannelSessionState& state) {
    std::vector<std::string> state_drives;
    for (const auto& d : state.drives) state_drives.push_back(d.name);
    if (state.controlled != settings.controlled || state_drives != drive_names) {
      throw std::invalid_argument(
          "resume refused: the saved session's drive or controlled channels are not this "
          "campaign's");
    }
    if (settings.trajectory == MultiChannelTrajectory::kSuperposed && !state.history.empty()) {
      throw std::invalid_argument(
          "resume refused: a campaign fitted around the trajectory cannot be resumed after "
          "iteration 0 (that replay is not recorded)");
    }
  };
  Eigen::MatrixXd id_response;
  Eigen::MatrixXd id_every_channel;  // correction.model nonlinear: what the vehicle fit sees
  if (given != nullptr) {
    if (resume != nullptr) require_state(resume->state);
  } else if (resume == nullptr) {
    id_every_channel = PlayAll(plant, id_drive.drive_m, settings.noise_seed * 1000);
    id_response = Select(id_every_channel, columns);
    if (observer != nullptr) observer->OnIdentification(id_drive.drive_m, id_response);
  } else {
    // The recorded run must be this campaign's: the same excitation, read back bit for bit.
    const Eigen::MatrixXd& recorded = resume->identification_drive_m;
    if (recorded.rows() != id_drive.drive_m.rows() || recorded.cols() != id_drive.drive_m.cols() ||
        (recorded - id_drive.drive_m).cwiseAbs().maxCoeff() != 0.0) {
      throw std::invalid_argument(
          "resume refused: the recorded identification drive is not the excitation of these "
          "settings");
    }
    if (resume->identification_response.rows() != recorded.rows() ||
        resume->identification_response.cols() !=
            static_cast<Eigen::Index>(settings.controlled.size())) {
      throw std::invalid_argument(
          "resume refused: the recorded identification response has not one column per "
          "controlled channel and the drive's samples");
    }
    require_state(resume->state);
    id_response = resume->identification_response;
  }
  if (given == nullptr) ++result.replays;

  const Eigen::Index n = reference.rows();
  const auto build = [&](const correction::MatrixResponseFn& g,
                         const correction::WeightFn& weight) {
    return std::make_shared<const correction::MultiChannelInverse>(
        correction::MultiChannelInverse::Build(g, n, fs, settings.inverse, settings.coupling,
                                               weight));
  };
  // The check of an inverse against a measured H1 on its coherent bins.
  const auto check = [&](const correction::MultiChannelInverse& inv,
                         const correction::FrfMatrixEstimate& h1) {
    const Eigen::VectorXd& omega = inv.grid().omega;
    return inv.CheckConvergence(
        correction::TabulatedMatrixResponse(h1)(omega), settings.correction.gain,
        correction::MultipleCoherenceWeight(h1, settings.coherence_threshold)(omega));
  };
  struct Choice {
    std::shared_ptr<const correction::MultiChannelInverse> inverse;
    std::string model;
    correction::MatrixConvergenceReport report;
    MultiChannelModel data;  // G as model.json holds it (h1 only for frf)
  };
  const auto describe = [](const std::string& name, const correction::MatrixConvergenceReport& r) {
    std::ostringstream line;
    line << name << ": " << r.max_factor << " at " << r.worst_frequency_hz << " Hz";
    return line.str();
  };
  // Read inside the fits' loops: a stop ends one with core::EstimationStopped.
  const core::StopFlag* const fit_stop = observer != nullptr ? observer->FitStopFlag() : nullptr;
  // Every model of the settings fitted to (u, y), the one whose inverse contracts best against
  // the H1 of (u, y) chosen; `lines` gets one line per candidate.
  const auto fit = [&](const Eigen::MatrixXd& u, const Eigen::MatrixXd& y,
                       const correction::FrfMatrixEstimate& h1, std::vector<std::string>& lines) {
    Choice best;
    best.data.method = settings.method;
    best.data.sample_rate_hz = fs;
    if (settings.method == MultiChannelMethod::kFrf) {
      best.data.h1 = h1;
      best.inverse =
          build(best.data.Response(), best.data.Weight(settings.coherence_threshold));
      best.model = "H1";
      best.report = check(*best.inverse, h1);
      lines.push_back(describe(best.model, best.report));
      return best;
    }
    for (Eigen::Index order : settings.orders) {
      core::SubspaceOptions subspace;
      subspace.order = order;
      subspace.weighting = settings.weighting;
      subspace.stop = fit_stop;
      std::ostringstream name;
      core::StateSpaceModel model;
      if (settings.method != MultiChannelMethod::kPem) {
        const core::SubspaceResult result = core::EstimateSubspace(u, y, subspace, 1.0 / fs);
        model = result.model;
        name << "ss(" << result.order << ", " << core::ToString(settings.weighting) << ")";
      } else {
        core::StateSpacePemOptions pem;
        pem.stop = fit_stop;
        model = core::EstimateStateSpacePem(u, y, subspace, pem, 1.0 / fs).model;
        name << "ssest(" << model.order() << ", " << core::ToString(settings.weighting)
             << " start)";
      }
      MultiChannelModel data = best.data;
      data.state_space = model;
      auto candidate = build(data.Response(), data.Weight(settings.coherence_threshold));
      const correction::MatrixConvergenceReport report = check(*candidate, h1);
      lines.push_back(describe(name.str(), report));
      if (!best.inverse || report.max_factor < best.report.max_factor) {
        best = {std::move(candidate), name.str(), report, std::move(data)};
      }
    }
    if (settings.low_band_hz > 0) {
      // The low band at a decimated rate (always by subspace), blended below low_band_hz.
      const int d = settings.low_band_decimation;
      const Eigen::MatrixXd ul = Decimate(u, fs, settings.low_band_hz, d);
      const Eigen::MatrixXd yl = Decimate(y, fs, settings.low_band_hz, d);
      Choice blended = best;
      for (Eigen::Index order : settings.low_band_orders) {
        core::SubspaceOptions subspace;
        subspace.order = order;
        subspace.weighting = settings.weighting;
        subspace.stop = fit_stop;
        const core::SubspaceResult low = core::EstimateSubspace(ul, yl, subspace, d / fs);
        // G blended (MultiChannelModel::Response): the low model below low_band_hz / 2.
        MultiChannelModel data = best.data;
        data.low_band_hz = settings.low_band_hz;
        data.low_band_decimation = d;
        data.low_band = low.model;
        auto candidate = build(data.Response(), data.Weight(settings.coherence_threshold));
        const correction::MatrixConvergenceReport report = check(*candidate, h1);
        std::ostringstream name;
        name << best.model << " + low ss(" << low.order << ", /" << d << ")";
        lines.push_back(describe(name.str(), report));
        if (report.max_factor < blended.report.max_factor || blended.inverse == best.inverse) {
          blended = {std::move(candidate), name.str(), report, std::move(data)};
        }
      }
      best = std::move(blended);
    }
    return best;
  };

  // With learning.prior measured, the chosen inverse carries its model's distance from the H1 it
  // was checked against, per bin and controlled channel: the learning's per-bin prior.
  const auto measure = [&](Choice c, const correction::FrfMatrixEstimate& h) {
    if (settings.correction.learning.mode == correction::MatrixLearningMode::kNone ||
        settings.correction.learning.prior != correction::MatrixLearningPrior::kMeasured) {
      return c;
    }
    c.inverse = std::make_shared<const correction::MultiChannelInverse>(
        c.inverse->WithModelDistance(correction::ModelDistanceFromH1(
            h, c.inverse->ModelResponse(), c.inverse->grid().omega, settings.coherence_threshold)));
    return c;
  };
  Choice rest;
  if (given != nullptr) {
    // The given model's inverse, built as the campaign that identified it built it, checked
    // against that campaign's H1.
    rest.data = *given;
    rest.model = given->name;
    rest.inverse = build(given->Response(), given->Weight(settings.coherence_threshold));
    rest.report = check(*rest.inverse, given->h1);
    rest = measure(std::move(rest), given->h1);
  } else {
    const correction::FrfMatrixEstimate h1 = correction::EstimateFrfMatrixH1(
        id_drive.drive_m, id_response, fs, drive_names, settings.controlled, settings.welch);
    try {
      rest = measure(fit(id_drive.drive_m, id_response, h1, result.candidates), h1);
    } catch (const core::EstimationStopped&) {
      // Stopped (kRunning) with no model: a fresh run's resume starts from the identification; a
      // resumed one keeps what its directory recorded (the summary is written again from it).
      if (resume != nullptr && !resume->state.history.empty()) {
        result.replays += static_cast<int>(resume->state.history.size());
        TakeRecord(resume->state, result);
      }
      return result;
    }
    rest.data.name = rest.model;
    rest.data.drives = drive_names;
    rest.data.drive_units.assign(drive_names.size(), "m");
    rest.data.controlled = settings.controlled;
    rest.data.controlled_units = controlled_units;
    rest.data.h1 = h1;
    rest.data.check = rest.report;
    rest.data.candidates = result.candidates;
  }
  result.model = rest.model;
  result.convergence_check = rest.report;
  result.model_data = std::make_shared<const MultiChannelModel>(rest.data);

  // correction.model nonlinear: M fitted to the identification run (or the recorded fit, or M
  // as given), then every drive from the inner solve on it.
  std::optional<rig_sim::RoadSimulatorRig> vehicle;
  const rig_sim::RoadSimulatorConfig vehicle_start =
      nonlinear ? NoiseFreeModel(*vm.start) : rig_sim::RoadSimulatorConfig{};
  Eigen::VectorXd vehicle_x;  // M's current log factors
  // refit replays: what M is fitted to again after every replay (the identification run first).
  const bool refit = nonlinear && vm.refit == VehicleRefit::kReplays;
  std::vector<VehicleFitRecord> vehicle_records;
  std::optional<VehicleModelFit> pending_refit;  // the refit the next solve runs on
  if (nonlinear) {
    const rig_sim::RoadSimulatorConfig& start = vehicle_start;
    VehicleModelFit fit;
    if (resume != nullptr && resume->vehicle_fit) {
      fit = *resume->vehicle_fit;
      if (fit.parameters != FittedVehicleParameters(start)) {
        throw std::invalid_argument(
            "resume refused: the recorded vehicle model fit is not of this vehicle model's "
            "parameters");
      }
    } else if (vehicle_fitted) {
      try {
        fit = FitVehicleModel(start, id_drive.drive_m, id_every_channel, fs, vm, fit_stop);
      } catch (const core::EstimationStopped&) {
        return result;  // stopped (kRunning) before the session: started again from the run
      }
    } else {
      fit.parameters = FittedVehicleParameters(start);
      fit.log_factors = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(fit.parameters.size()));
      fit.report = "not fitted (fit_linearisations 0)";
    }
    vehicle_x = fit.log_factors;
    if (refit && resume == nullptr) {
      vehicle_records.push_back({id_drive.drive_m, id_every_channel, 1.0});
      if (observer != nullptr) observer->OnVehicleRecord(-1, vehicle_records.back());
    } else if (refit) {
      // Resumed: the run and every replay the state holds, as recorded; M the last refit's.
      if (resume->vehicle_records.size() != resume->state.history.size() + 1) {
        throw std::invalid_argument(
            "resume refused: the vehicle model's records (the identification run and every "
            "replay, every channel) are not all recorded");
      }
      vehicle_records = resume->vehicle_records;
      if (resume->vehicle_refit) {
        if (resume->vehicle_refit->log_factors.size() != vehicle_x.size()) {
          throw std::invalid_argument(
              "resume refused: the recorded vehicle model refit is not of this vehicle model's "
              "parameters");
        }
        vehicle_x = resume->vehicle_refit->log_factors;
      }
    }
    vehicle.emplace(WithLogFactors(start, vehicle_x));
    result.vehicle_fit = fit;
    if (observer != nullptr) observer->OnVehicleModelFit(fit);
  }
  // The inner solve's campaign on M: the same settings, its linear model given, inner_iterations
  // corrections, no tolerance stop (its best drive is what is wanted).
  MultiChannelCampaignSettings inner = settings;
  inner.vehicle_model = VehicleModelOptions{};
  inner.correction.max_iterations = vm.inner_iterations;
  inner.correction.tolerance_percent = 0.0;
  // The outer session decides on the rig's replays; its own learned G would not be used.
  correction::MultiChannelOptions outer = settings.correction;
  if (nonlinear) outer.learning.mode = correction::MatrixLearningMode::kNone;
  // The campaign's stop request, asked by the inner solve before each of its simulations of M.
  struct InnerStop final : MultiChannelCampaignObserver {
    explicit InnerStop(MultiChannelCampaignObserver* outer) : outer(outer) {}
    bool StopRequested() override { return outer != nullptr && outer->StopRequested(); }
    MultiChannelCampaignObserver* outer;
  } inner_stop(observer);
  // The pending drive of `s` solved on M from its best iteration (from rest for iteration 0):
  // u = S(T(u_b) + gamma T(delta)), delta the inner campaign's best drive on the change plant
  // and T undoing the taper (UndoTapers), so that u = u_b + gamma delta where S clips nothing:
  // the played drive's ends are not tapered again by every correction. False: a stop request
  // ended the solve; nothing is recorded or offered, the pending drive stays unsolved (a resume
  // solves it again: MultiChannelResumePoint::pending_solved).
  const auto solve_on_model = [&](correction::MultiChannelSession& s) {
    if (inner_stop.StopRequested()) return false;  // not even M(S(u_b)) simulated
    const correction::MultiChannelSessionState& st = s.state();
    ModelCorrectionRecord record;
    record.index = st.pending.index;
    record.base = st.best_index;
    const bool from_rest = st.best_index < 0;
    record.gain = from_rest ? 1.0 : st.gain;
    const Eigen::MatrixXd base =
        from_rest ? Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(drives.size()))
                  : UndoTapers(st.best_drive_m, fs, settings.correction.safety);
    const Eigen::MatrixXd error = from_rest ? reference : st.best_error;
    std::string refused;
    Eigen::MatrixXd next;
    try {
      ModelChangePlant change(*vehicle, base, drives, settings.correction.safety);
      if (!from_rest) {
        const Eigen::MatrixXd predicted = Select(change.base_response(), columns);
        const Eigen::MatrixXd measured = reference - error;
        record.mismatch_percent =
            correction::ComputeChannelMetrics(reference, reference - (measured - predicted),
                                              st.best_drive_m, s.window(), settings.controlled)
                .rel_rms_error_percent;
      }
      const MultiChannelCampaignResult solve = RunMultiChannelCampaignWithModel(
          change, error, fs, *result.model_data, inner, &inner_stop);
      if (solve.status == correction::SessionStatus::kRunning) return false;  // stopped
      record.inner_runs = static_cast<int>(solve.iterations.size());
      record.inner_worst_percent = solve.final_worst_percent;
      record.inner_message = solve.message;
      if (solve.final_drive_m.rows() != n) {
        refused = "the solve on the vehicle model kept no drive: " + solve.message;
      } else {
        next = base + record.gain * UndoTapers(solve.final_drive_m, fs, settings.correction.safety);
      }
    } catch (const std::invalid_argument& e) {
      refused = std::string("the solve on the vehicle model failed: ") + e.what();
    } catch (const core::EstimationStopped&) {
      throw;  // not raised here (the inner solve has no stop flag): a stop stays a stop
    } catch (const std::runtime_error& e) {
      // M itself failed (CVODE on the model): nothing to offer; the rig played nothing of it.
      refused = std::string("the solve on the vehicle model failed: ") + e.what();
    }
    record.refit = std::move(pending_refit);
    pending_refit.reset();
    result.model_corrections.push_back(record);
    if (observer != nullptr) observer->OnModelCorrection(record);
    if (refused.empty()) {
      s.OfferDrive(next);
    } else {
      s.RefusePending(refused);
    }
    return true;
  };

  if (observer != nullptr) observer->OnModel(result);

  // With M every drive played is the solve's: the session's own are candidates it replaces, and
  // one the safety pass refuses ends nothing (only a drive that would be played may).
  const correction::OwnDrives own =
      nonlinear ? correction::OwnDrives::kReplaced : correction::OwnDrives::kPlayed;
  correction::MultiChannelSession session =
      resume == nullptr
          ? correction::MultiChannelSession(reference, fs, drives, settings.controlled, outer,
                                            rest.inverse, own)
          : correction::MultiChannelSession::Resume(resume->state, rest.inverse, own);
  // Every iteration recorded before the interruption was a replay.
  if (resume != nullptr) result.replays += static_cast<int>(session.history().size());
  // refit replays: M fitted again from its current factors on every record so far (the
  // header's weights); the next solve records it. False: the fit's stop flag ended it (M and its
  // factors unchanged, nothing recorded): the campaign stops as in the solve, the state saved
  // with the pending drive unsolved, and a resume refits on the same records first.
  const auto refit_on_records = [&] {
    const std::vector<double> w =
        VehicleRecordWeights(static_cast<int>(vehicle_records.size()) - 1);
    for (std::size_t k = 0; k < w.size(); ++k) vehicle_records[k].weight = w[k];
    try {
      pending_refit = FitVehicleModelToRecords(vehicle_start, vehicle_records, fs, vm, vehicle_x,
                                               vm.refit_linearisations, fit_stop);
    } catch (const core::EstimationStopped&) {
      return false;
    } catch (const std::exception& e) {
      pending_refit = VehicleModelFit{};
      pending_refit->parameters = FittedVehicleParameters(vehicle_start);
      pending_refit->log_factors = vehicle_x;
      pending_refit->report = std::string("refit failed, factors kept: ") + e.what();
    }
    vehicle_x = pending_refit->log_factors;
    vehicle.emplace(WithLogFactors(vehicle_start, vehicle_x));
    return true;
  };
  // Resumed, the pending drive in the state is the model's unless a stop ended its solve. A stop
  // in the solve came after the refit of the last replay, which only the solve records: it is
  // run again from the last recorded refit on the same records, as the uninterrupted run did.
  bool stopped_in_solve = false;
  if (nonlinear && !session.done() && (resume == nullptr || !resume->pending_solved)) {
    stopped_in_solve =
        refit && resume != nullptr && !resume->state.history.empty() && !refit_on_records();
    if (!stopped_in_solve) stopped_in_solve = !solve_on_model(session);
  }
  if (observer != nullptr) observer->OnSessionState(session.state());
  bool around_trajectory_done = settings.trajectory == MultiChannelTrajectory::kRest;
  // Resumed with the pending drive's replay on disk but not the state saved after it: adopted
  // (counted, not played again) when the drive is the one the session plays next.
  bool adopt = resume != nullptr && resume->unsaved_response.size() > 0;
  while (!stopped_in_solve && !session.done()) {
    if (observer != nullptr && observer->StopRequested()) break;
    const correction::MultiChannelPendingDrive& d = session.pending();
    if (!around_trajectory_done && d.index == 1) {
      // Identification around the trajectory: u_0 + e once, the models fitted to the change it
      // makes, as the single-channel campaign does (docs/correction.md, "Several channels on
      // the road simulators").
      around_trajectory_done = true;
      const Eigen::MatrixXd& u0 = session.state().best_drive_m;
      const Eigen::MatrixXd y0 = reference - session.state().best_error;
      correction::ExcitationOptions around = excitation;
      around.duration_s = static_cast<double>(n) / fs;
      around.level_m = settings.trajectory_level_m;
      around.seed = excitation.seed + 1;
      std::string skipped;
      Eigen::MatrixXd played = u0;
      try {
        const correction::MultiChannelExcitation e = correction::GenerateMultiChannelExcitation(
            around, drives, settings.correction.safety, settings.excitation_shape);
        if (e.drive_m.rows() != n) throw std::invalid_argument("the excitation has another length");
        played += e.drive_m;
      } catch (const std::invalid_argument& e) {
        skipped = std::string("no replay around the trajectory: ") + e.what();
      }
      for (std::size_t c = 0; c < drives.size() && skipped.empty(); ++c) {
        const auto col = static_cast<Eigen::Index>(c);
        const correction::SafeDrive safe = correction::MakeSafeDrive(
            played.col(col), fs, drives[c].limits, settings.correction.safety);
        if (safe.refused) {
          skipped = "no replay around the trajectory: u_0 + e refused: channel '" + drives[c].name +
                    "': " + safe.message;
        } else {
          played.col(col) = safe.drive_m;
        }
      }
      Eigen::MatrixXd y;
      if (skipped.empty()) {
        try {
          y = Play(plant, played, settings.noise_seed * 1000 + 500, columns);
          ++result.replays;
        } catch (const std::invalid_argument& e) {
          skipped = std::string("no replay around the trajectory: u_0 + e refused by the rig: ") +
                    e.what();
        }
      }
      if (!skipped.empty()) {
        result.trajectory_candidates.push_back(skipped);
      } else {
        const Eigen::MatrixXd du = played - u0;
        const Eigen::MatrixXd dy = y - y0;
        const correction::FrfMatrixEstimate h1_around = correction::EstimateFrfMatrixH1(
            du, dy, fs, drive_names, settings.controlled, settings.welch);
        Choice best;
        try {
          best = fit(du, dy, h1_around, result.trajectory_candidates);
        } catch (const core::EstimationStopped&) {
          break;  // stopped (kRunning) after iteration 0, as before the next replay
        }
        const correction::MatrixConvergenceReport rest_around = check(*rest.inverse, h1_around);
        result.trajectory_candidates.push_back(describe(rest.model + " (rest)", rest_around));
        if (rest_around.max_factor <= best.report.max_factor) {
          best = {rest.inverse, rest.model, rest_around, rest.data};
        } else {
          result.trajectory_model = true;
          result.model = best.model + " around the trajectory";
        }
        result.convergence_check = best.report;
        if (best.inverse != rest.inverse) best = measure(std::move(best), h1_around);
        session.ReplaceInverse(best.inverse);
      }
      if (session.done()) break;
    }
    Eigen::MatrixXd every_channel;
    Eigen::MatrixXd response;
    // The unsaved replay holds the controlled channels only; with refit replays the vehicle
    // records need every channel, so there it is adopted only with its record of every channel
    // (the same drive and, in the controlled columns, the same response), or as the last
    // replay, else played again.
    const auto same = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
      return a.rows() == b.rows() && a.cols() == b.cols() && a == b;
    };
    const VehicleFitRecord* unsaved_record =
        adopt && resume->unsaved_vehicle_record ? &*resume->unsaved_vehicle_record : nullptr;
    const bool record_fits =
        unsaved_record != nullptr && same(unsaved_record->drive, d.drive_m) &&
        unsaved_record->measured.rows() == n &&
        unsaved_record->measured.cols() ==
            static_cast<Eigen::Index>(plant.response_channels().size()) &&
        same(Select(unsaved_record->measured, columns), resume->unsaved_response);
    // The replay at the iteration limit ends the session whatever it measures: no refit follows
    // it, so it has no record and needs none.
    const bool last = d.index >= session.state().options.max_iterations;
    if (adopt && (!refit || record_fits || last) && d.index == resume->state.pending.index &&
        same(d.drive_m, resume->unsaved_drive_m) && resume->unsaved_response.rows() == n &&
        resume->unsaved_response.cols() == static_cast<Eigen::Index>(columns.size())) {
      response = resume->unsaved_response;  // played before the interruption (its noise stream)
      if (refit && record_fits) every_channel = unsaved_record->measured;
    } else {
      try {
        every_channel = PlayAll(plant, d.drive_m,
                                settings.noise_seed * 1000 + static_cast<std::uint64_t>(d.index) + 1);
      } catch (const std::invalid_argument& e) {
        // The plant refused a drive the session's per-channel safety pass let through (a rig's
        // motion guard predicts the closed loop, the drive check sees only the drive): nothing
        // was played, so the campaign ends there as the session does when its own pass
        // refuses, with the best drive and the history kept.
        session.RefusePending(e.what());
        break;
      }
      response = Select(every_channel, columns);
    }
    adopt = false;
    ++result.replays;
    const Eigen::MatrixXd played = d.drive_m;  // SubmitResponse replaces the pending drive
    session.SubmitResponse(response);
    if (observer != nullptr) observer->OnIteration(session.history().back(), played, response);
    if (refit && !session.done()) {
      // M fitted again from its current factors on the run and every replay so far (the
      // header's weights); a stop in it stops the campaign before the solve.
      vehicle_records.push_back({played, std::move(every_channel), 0.0});
      if (observer != nullptr) {
        observer->OnVehicleRecord(session.history().back().index, vehicle_records.back());
      }
      stopped_in_solve = !refit_on_records();
    }
    if (nonlinear && !session.done() && !stopped_in_solve) {
      stopped_in_solve = !solve_on_model(session);
    }
    if (observer != nullptr) observer->OnSessionState(session.state());
  }
  result.status = session.status();
  result.message = session.message();
  TakeRecord(session.state(), result);
  return result;
}

}  // namespace

MultiChannelCampaignResult RunMultiChannelCampaign(rig_sim::MultiChannelPlant& plant,
                                                   const Eigen::MatrixXd& reference,
                                                   double reference_rate_hz,
                                                   const MultiChannelCampaignSettings& settings,
                                                   MultiChannelCampaignObserver* observer) {
  return Run(plant, reference, reference_rate_hz, settings, observer, nullptr, nullptr);
}

MultiChannelCampaignResult RunMultiChannelCampaignWithModel(
    rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& reference, double reference_rate_hz,
    const MultiChannelModel& model, const MultiChannelCampaignSettings& settings,
    MultiChannelCampaignObserver* observer) {
  return Run(plant, reference, reference_rate_hz, settings, observer, nullptr, &model);
}

MultiChannelCampaignResult ResumeMultiChannelCampaign(rig_sim::MultiChannelPlant& plant,
                                                      const MultiChannelResumePoint& resume,
                                                      const MultiChannelCampaignSettings& settings,
                                                      MultiChannelCampaignObserver* observer) {
  return Run(plant, resume.state.reference, resume.state.sample_rate_hz, settings, observer,
             &resume, nullptr);
}

}  // namespace rigloop::services
