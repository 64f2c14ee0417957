// The nonlinear model M of a road simulator that a multi-channel campaign corrects on
// (`correction.model: nonlinear`; docs/correction.md, "The nonlinear model of the rig as a
// campaign setting"): a rig_sim::RoadSimulatorRig of the lab's vehicle model (a road-simulator
// rig YAML: the structure and starting parameters) without transducer noise, its parameters
// fitted to the campaign's identification run, and the plant the correction's inner solve runs
// on. The correction with output-mismatch compensation: with u_b played and y_b measured,
//   u_next = S(u_b + gamma delta),  delta solving  M(S(u_b + delta)) - M(S(u_b)) = r - y_b,
// S the per-channel MakeSafeDrive every played drive takes (multi_channel_campaign.cpp runs the
// solve). The fit: Levenberg-Marquardt on the output error of every corner's response channel the
// rig records (not the body points', accelerometers.body_points: on a rigid body they repeat the
// body corners'), over log factors x on FittedVehicleParameters of the starting model:
//   r_j(x) = (y_j - M_x(u)_j) / rms(y_j),  F(x) = r'r / N,  J by forward differences of 1 %.
// SI units throughout.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/estimation_result.hpp"
#include "correction/drive_safety.hpp"
#include "correction/multi_channel_signals.hpp"
#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/road_simulator_config.hpp"
#include "rig_sim/road_simulator_rig.hpp"

namespace rigloop::services {

// What the campaign's corrections are computed from: the session's linear inverse (kLinear),
// or the inner solve on the nonlinear model M (kNonlinear).
enum class CorrectionModel { kLinear, kNonlinear };
std::string ToString(CorrectionModel model);  // "linear", "nonlinear"
// @throws std::invalid_argument naming the known values.
CorrectionModel CorrectionModelFromString(const std::string& name);

// Whether M is fitted again on the played replays: never (kNone, M stays the identification
// run's fit), or after every replay on the run and the replays so far (kReplays).
enum class VehicleRefit { kNone, kReplays };
std::string ToString(VehicleRefit refit);  // "none", "replays"
// @throws std::invalid_argument naming the known values.
VehicleRefit VehicleRefitFromString(const std::string& name);

struct VehicleModelOptions {
  CorrectionModel model = CorrectionModel::kLinear;
  // The rig YAML the model came from (messages and the campaign's record only); `start` is what
  // is used. With kNonlinear `start` must be set (the front end loads `file` into it).
  std::string file;
  std::optional<rig_sim::RoadSimulatorConfig> start;
  // Levenberg-Marquardt linearisations of the fit on the identification run; 0: M as given.
  int fit_linearisations = 10;
  // The first fit_duration_s of the identification run are fitted (0: all of it): each
  // evaluation is one simulation of that window.
  double fit_duration_s = 0.0;
  int fit_threads = 1;       // the Jacobian's columns simulated on this many threads; >= 1
  int inner_iterations = 8;  // corrections of the inner solve (each one simulation of M); >= 1
  // kReplays: after every replay, refit_linearisations linearisations from M's current factors
  // on the identification run and the replays so far, each cut to fit_duration_s (header).
  VehicleRefit refit = VehicleRefit::kNone;
  int refit_linearisations = 2;  // >= 1
  bool Validate(std::string* error) const;
};

// M's config: `config` with every transducer noise-free (noise_std 0, 32 bits).
rig_sim::RoadSimulatorConfig NoiseFreeModel(rig_sim::RoadSimulatorConfig config);

// The parameters the fit moves, by their YAML keys (those most likely wrong in a lab's model and
// seen by the responses): the sprung mass and pitch inertia (and roll inertia on a full car),
// per axle the unsprung mass, spring, tyre stiffness and the four damper slopes, the valve's
// rated flow, the oil's bulk modulus and the actuator's moving mass (19 on the half car).
std::vector<std::string> FittedVehicleParameters(const rig_sim::RoadSimulatorConfig& config);
// Their values in `config`, in that order.
std::vector<double> FittedVehicleValues(const rig_sim::RoadSimulatorConfig& config);
// `start` with FittedVehicleParameters(start)[j] times exp(log_factors[j]).
// @throws std::invalid_argument if log_factors has not one entry per fitted parameter.
rig_sim::RoadSimulatorConfig WithLogFactors(const rig_sim::RoadSimulatorConfig& start,
                                            const Eigen::VectorXd& log_factors);

// The outcome of FitVehicleModel (a result, not an exception: a fit that gains nothing keeps
// the start, log_factors 0).
struct VehicleModelFit {
  std::vector<std::string> parameters;  // FittedVehicleParameters of the start
  Eigen::VectorXd log_factors;  // x at the end; the fitted model is WithLogFactors(start, x)
  double initial_cost = 0.0;    // F at the start model
  double final_cost = 0.0;      // F at x
  int linearisations = 0;
  int simulations = 0;  // of the fitted window
  double window_s = 0.0;
  std::string report;  // Levenberg-Marquardt's BriefReport
};

// A versioned text form ("rigloop.vehicle_model_fit/1", doubles to 17 significant digits: the
// log factors read back are the fitted ones bit for bit).
std::string SerializeVehicleModelFit(const VehicleModelFit& fit);
// @throws std::invalid_argument naming the first malformed line.
VehicleModelFit DeserializeVehicleModelFit(const std::string& text);

// One record the fit sees: a drive played (N x n_d, m), every response channel it gave
// (N x n_y, in M's channel order) and its weight w_k (the header's F).
struct VehicleFitRecord {
  Eigen::MatrixXd drive;
  Eigen::MatrixXd measured;
  double weight = 1.0;
};

// The header's weights for the identification run and `replays` replays (w sums to 1).
std::vector<double> VehicleRecordWeights(int replays);

// Fits `start` to the records from log factors x0 (the fit's start point; its cost is
// initial_cost), `linearisations` linearisations; every record cut to options.fit_duration_s
// (all of it when 0 or longer; a window M's drive check refuses as it is, cut where the drive
// moves, is played on with the record's own drive faded to rest over up to 1 s after it, only
// the window's rows compared). A point where M cannot be simulated on any record is outside the
// domain; `stop` is read between the records' simulations. The returned fit's window_s is the
// sum of the records' fitted windows.
// @throws std::invalid_argument if there is no record, x0 has not one entry per fitted
//         parameter, a record's shapes do not fit M, a weight is not positive or a measured
//         channel is zero; core::EstimationStopped when `stop` is set during the fit.
VehicleModelFit FitVehicleModelToRecords(const rig_sim::RoadSimulatorConfig& start,
                                         const std::vector<VehicleFitRecord>& records,
                                         double sample_rate_hz, const VehicleModelOptions& options,
                                         const Eigen::VectorXd& x0, int linearisations,
                                         const core::StopFlag* stop = nullptr);

// Fits `start` to an identification run: `drive` (N x n_d, m) played on the rig, `measured`
// (N x n_y) every response channel it recorded, in M's channel order. Only the first
// options.fit_duration_s are used (all when 0 or longer than the run).
// @throws std::invalid_argument if the shapes do not fit M or a measured channel is zero (its
//         rms divides); core::EstimationStopped when `stop` is set during the fit.
VehicleModelFit FitVehicleModel(const rig_sim::RoadSimulatorConfig& start,
                                const Eigen::MatrixXd& drive, const Eigen::MatrixXd& measured,
                                double sample_rate_hz, const VehicleModelOptions& options,
                                const core::StopFlag* stop = nullptr);

// The fit's start must be simulated: M (`start`) plays the identification drive's fitted window
// (options.fit_duration_s) once, before the run is played, as FitVehicleModel plays it (a window
// cut where the drive moves played on to rest after it: FitVehicleModelToRecords).
// @throws std::invalid_argument "<source>: its start cannot be simulated on ...: <why>" (one
//         line) if M throws there (CVODE failing on the starting parameters) or answers NaN/inf.
void RequireVehicleModelSimulates(const rig_sim::RoadSimulatorConfig& start,
                                  const Eigen::MatrixXd& drive, double sample_rate_hz,
                                  const VehicleModelOptions& options, const std::string& source);

// The model must stand for the rig: the same rate, drive channels (by name and order, with the
// rig's stroke, velocity and acceleration limits: M's own drive check and motion guard act in
// the fit and the inner solve) and response channels (by name and order).
// @throws std::invalid_argument "<source>: ..." naming the first channel that differs.
void RequireVehicleModelFits(const rig_sim::MultiChannelPlant& model,
                             const rig_sim::MultiChannelPlant& rig, const std::string& source);

// Every column of `drive` (N x limits.size()) through MakeSafeDrive against its own channel's
// limits, as every played drive; *notes (may be null) gets "<channel> clipped; " per channel the
// pass scaled or clipped.
// @throws std::invalid_argument "drive refused: <channel>: ..." for a channel it refuses.
Eigen::MatrixXd MakeSafeDrives(const Eigen::MatrixXd& drive, double sample_rate_hz,
                               const std::vector<correction::DriveChannelLimits>& limits,
                               const correction::DriveSafetyOptions& safety,
                               std::string* notes = nullptr);

// Every column of `drive` with its taper undone (correction::UndoCosineTaper, safety.taper_s):
// for a drive d that MakeSafeDrives passed unclipped, S(UndoTapers(d)) is d again.
Eigen::MatrixXd UndoTapers(const Eigen::MatrixXd& drive, double sample_rate_hz,
                           const correction::DriveSafetyOptions& safety);

// The plant "delta -> M(S(base + T(delta))) - M(S(base))", every response channel, T =
// UndoTapers: the change a drive change makes on the model along the base trajectory, for the
// drive as it would be played. With base = T(u_b), u_b played, S(base) is u_b and the change
// played is delta itself (delta already tapered by the inner session's own pass): neither the
// base nor the change is tapered twice. A drive S refuses is refused (std::invalid_argument, as
// a rig's guard refuses).
class ModelChangePlant final : public rig_sim::MultiChannelPlant {
 public:
  // @pre model outlives this. Simulates M(S(base)) once.
  ModelChangePlant(rig_sim::RoadSimulatorRig& model, Eigen::MatrixXd base,
                   std::vector<correction::DriveChannelLimits> limits,
                   correction::DriveSafetyOptions safety);
  const std::string& rig_id() const override { return model_.rig_id(); }
  double sample_rate_hz() const override { return model_.sample_rate_hz(); }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override {
    return model_.drive_channels();
  }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return model_.response_channels();
  }
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override;
  const Eigen::MatrixXd& base_response() const { return base_response_; }  // M(S(base))

 private:
  rig_sim::RoadSimulatorRig& model_;
  Eigen::MatrixXd base_;
  std::vector<correction::DriveChannelLimits> limits_;
  correction::DriveSafetyOptions safety_;
  Eigen::MatrixXd base_response_;
};

}  // namespace rigloop::services
