// The simulated multi-axis road simulators as MultiChannelPlants (docs/rig_sim.md, "Multi-axis
// rigs"): the model of RoadSimulatorDynamics integrated by CVODE from controller tick to controller
// tick, every actuator closed by its own discrete PID + high-pass feed-forward displacement
// controller with a zero-order hold into its valve (the MSP25's controller, msp25_rig.hpp), every
// channel sampled through a seeded, quantised transducer behind a 4th-order Butterworth
// anti-alias filter.
//
// Drive channels: "<corner>.drive" (displacement command, m), corners "front", "rear" (two-post)
// or "front_left", "front_right", "rear_left", "rear_right" (four-poster), each with the
// actuator's limits. Response channels, in this order:
//   "<corner>.displacement"        actuator displacement (LVDT), m
//   "<corner>.force"               tyre contact force on the pad (load cell), N, static load in
//   "wheel.<corner>.acceleration"  the wheel's (unsprung mass's) vertical acceleration, m/s²
//   "body.<corner>.acceleration"   the body's vertical acceleration over the corner, m/s²
//   "body.<point>.acceleration"    the same at each of accelerometers.body_points (seat rails:
//                                  z̈ + x θ̈ + y φ̈ at the point), in their order, m/s²
// (accelerations from rest: gravity is not in them). Noise: transducer noise and quantisation per
// channel, the displacement drawn per controller tick (the controller sees it), the others per
// output sample; one stream per channel mixed from the config's seed and PlayOptions::noise_stream
// (same stream, same drive: bit-identical). Every replay starts from static equilibrium.
// Safety: RequireSafeDrives (every column through core::CheckDrive against its channel's
// limits) before anything is played; then the replay is computed and released only if every
// piston stayed within its stroke and velocity limits at every controller tick (the motion guard,
// as Msp25Rig's), else it throws naming the channel.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/road_simulator_config.hpp"

namespace rigloop::rig_sim {

struct RoadSimulatorTrace {
  MultiChannelResponse response;
  Eigen::MatrixXd true_channels;          // N x n_r: the channels without filter and noise
  std::vector<double> peak_position_m;    // per actuator, max |x| over every controller tick
  std::vector<double> peak_velocity_m_s;  // per actuator, max |v|
  bool tyre_lifted_off = false;           // some tyre lost contact at some tick
  CvodeStats solver;
};

class RoadSimulatorRig final : public MultiChannelPlant {
 public:
  // @throws std::invalid_argument naming the field if !config.Validate().
  explicit RoadSimulatorRig(RoadSimulatorConfig config);

  const std::string& rig_id() const override { return config_.rig_id; }
  double sample_rate_hz() const override { return config_.actuator.rates.output_hz; }
  const std::vector<DriveChannel>& drive_channels() const override { return drives_; }
  const std::vector<ResponseChannel>& response_channels() const override { return responses_; }
  MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                            const PlayOptions& options) override;
  // As Play, with the true channels and the peaks. Same preconditions and throws.
  RoadSimulatorTrace PlayTrace(const Eigen::MatrixXd& drives, double sample_rate_hz,
                               const PlayOptions& options);

  const RoadSimulatorConfig& config() const { return config_; }

 private:
  RoadSimulatorConfig config_;
  std::vector<DriveChannel> drives_;
  std::vector<ResponseChannel> responses_;
};

}  // namespace rigloop::rig_sim
