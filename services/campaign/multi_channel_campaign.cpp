#include "services/campaign/multi_channel_campaign.hpp"

#include <memory>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/drive_check.hpp"
#include "core/state_space_pem.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_excitation.hpp"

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

// Plays on the plant and checks the answer's shape.
Eigen::MatrixXd Play(rig_sim::MultiChannelPlant& plant, const Eigen::MatrixXd& drive,
                     std::uint64_t stream, const std::vector<Eigen::Index>& columns) {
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
  return Select(response.samples, columns);
}

}  // namespace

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
  if (!welch.Validate(&why)) return fail("welch: " + why);
  if (!correction.Validate(&why)) return fail("correction: " + why);
  return true;
}

MultiChannelCampaignResult RunMultiChannelCampaign(rig_sim::MultiChannelPlant& plant,
                                                   const Eigen::MatrixXd& reference,
                                                   double reference_rate_hz,
                                                   const MultiChannelCampaignSettings& settings,
                                                   MultiChannelCampaignObserver* observer) {
  std::string error;
  if (!settings.Validate(&error)) throw std::invalid_argument("multi-channel campaign: " + error);
  const double fs = plant.sample_rate_hz();
  if (!core::SameSampleRate(reference_rate_hz, fs)) {
    std::ostringstream out;
    out << "reference refused: it is at " << reference_rate_hz << " Hz, the rig runs at " << fs
        << " Hz";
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
  correction::ExcitationOptions excitation = settings.excitation;
  excitation.sample_rate_hz = fs;
  const correction::MultiChannelExcitation id_drive =
      correction::GenerateMultiChannelExcitation(excitation, drives, settings.correction.safety);

  MultiChannelCampaignResult result;
  result.controlled = settings.controlled;
  const Eigen::MatrixXd id_response =
      Play(plant, id_drive.drive_m, settings.noise_seed * 1000, columns);
  ++result.replays;
  if (observer != nullptr) observer->OnIdentification(id_drive.drive_m, id_response);

  const correction::FrfMatrixEstimate h1 = correction::EstimateFrfMatrixH1(
      id_drive.drive_m, id_response, fs, drive_names, settings.controlled, settings.welch);
  const Eigen::Index n = reference.rows();
  const auto build = [&](const correction::MatrixResponseFn& g,
                         const correction::WeightFn& weight) {
    return std::make_shared<const correction::MultiChannelInverse>(
        correction::MultiChannelInverse::Build(g, n, fs, settings.inverse, settings.coupling,
                                               weight));
  };
  // The check of an inverse against the measured H1 on its coherent bins.
  const auto check = [&](const correction::MultiChannelInverse& inv) {
    const Eigen::VectorXd& omega = inv.grid().omega;
    return inv.CheckConvergence(
        correction::TabulatedMatrixResponse(h1)(omega), settings.correction.gain,
        correction::MultipleCoherenceWeight(h1, settings.coherence_threshold)(omega));
  };
  std::shared_ptr<const correction::MultiChannelInverse> inverse;
  if (settings.method == MultiChannelMethod::kFrf) {
    inverse = build(correction::TabulatedMatrixResponse(h1),
                    correction::MultipleCoherenceWeight(h1, settings.coherence_threshold));
    result.model = "H1";
    result.convergence_check = check(*inverse);
  } else {
    for (Eigen::Index order : settings.orders) {
      core::SubspaceOptions subspace;
      subspace.order = order;
      subspace.weighting = settings.weighting;
      std::ostringstream name;
      core::StateSpaceModel model;
      if (settings.method == MultiChannelMethod::kSubspace) {
        const core::SubspaceResult fit =
            core::EstimateSubspace(id_drive.drive_m, id_response, subspace, 1.0 / fs);
        model = fit.model;
        name << "ss(" << fit.order << ", " << core::ToString(settings.weighting) << ")";
      } else {
        model = core::EstimateStateSpacePem(id_drive.drive_m, id_response, subspace, {}, 1.0 / fs)
                    .model;
        name << "ssest(" << model.order() << ", " << core::ToString(settings.weighting)
             << " start)";
      }
      auto candidate = build(correction::StateSpaceMatrixResponse(model), {});
      const correction::MatrixConvergenceReport report = check(*candidate);
      std::ostringstream line;
      line << name.str() << ": " << report.max_factor << " at " << report.worst_frequency_hz
           << " Hz";
      result.candidates.push_back(line.str());
      if (!inverse || report.max_factor < result.convergence_check.max_factor) {
        inverse = std::move(candidate);
        result.model = name.str();
        result.convergence_check = report;
      }
    }
  }

  if (observer != nullptr) observer->OnModel(result);

  correction::MultiChannelSession session(reference, fs, drives, settings.controlled,
                                          settings.correction, inverse);
  while (!session.done()) {
    if (observer != nullptr && observer->StopRequested()) break;
    const correction::MultiChannelPendingDrive& d = session.pending();
    Eigen::MatrixXd response;
    try {
      response =
          Play(plant, d.drive_m,
               settings.noise_seed * 1000 + static_cast<std::uint64_t>(d.index) + 1, columns);
    } catch (const std::invalid_argument& e) {
      // The plant refused a drive the session's per-channel safety pass let through (a rig's
      // motion guard predicts the closed loop, the drive check sees only the drive): nothing was
      // played, so the campaign ends there as the session does when its own pass refuses, with
      // the best drive and the history kept.
      session.RefusePending(e.what());
      break;
    }
    ++result.replays;
    const Eigen::MatrixXd played = d.drive_m;  // SubmitResponse replaces the pending drive
    session.SubmitResponse(response);
    if (observer != nullptr) observer->OnIteration(session.history().back(), played, response);
  }
  result.status = session.status();
  result.message = session.message();
  result.iterations = session.history();
  result.final_percent = session.state().best_channel_percent;
  result.final_worst_percent = session.best_error_percent();
  result.final_drive_m = session.best_drive();
  return result;
}

}  // namespace rigloop::services
