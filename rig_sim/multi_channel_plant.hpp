// The interface of a rig with several actuators (a two-post or four-poster road simulator) and
// several measured channels: what a multi-channel campaign drives and identifies (issue "Multi-axis
// rigs"; docs/correction.md, "Several channels"). It knows nothing of the simulator's internals.
//
// Signals are matrices with one row per sample and one column per channel, in the order of
// drive_channels() and response_channels(): drives N x n_d (actuator displacement commands, m),
// responses N x n_r (in each channel's SI unit: m, N, m/s^2). A single-actuator Plant is the
// n_d = 1 case (SingleChannelAdapter).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rig_limits.hpp"
#include "rig_sim/plant.hpp"

namespace rigloop::rig_sim {

// What a response channel measures.
enum class ChannelQuantity { kDisplacement, kForce, kAcceleration };
// "displacement", "force", "acceleration".
std::string ToString(ChannelQuantity quantity);
// The SI unit of the quantity: "m", "N", "m/s^2".
std::string UnitOf(ChannelQuantity quantity);

// One actuator: the drive channel it takes and the limits no drive of it may exceed.
struct DriveChannel {
  std::string name;  // e.g. "front_left.drive"
  core::RigLimits limits;
};

// One measured channel.
struct ResponseChannel {
  std::string name;  // e.g. "front_left.displacement", "body.front.acceleration"
  ChannelQuantity quantity = ChannelQuantity::kDisplacement;
  // The rms of what the measurement adds to the true value (transducer noise and quantisation)
  // in the channel's unit; 0 when not known.
  double noise_rms = 0.0;
};

struct MultiChannelResponse {
  Eigen::MatrixXd samples;        // N x response_channels().size()
  bool stroke_limit_hit = false;  // some actuator reached an end stop
  bool valve_saturated = false;   // some valve command or spool reached +/-100 %
};

class MultiChannelPlant {
 public:
  virtual ~MultiChannelPlant() = default;

  virtual const std::string& rig_id() const = 0;
  virtual double sample_rate_hz() const = 0;
  virtual const std::vector<DriveChannel>& drive_channels() const = 0;
  virtual const std::vector<ResponseChannel>& response_channels() const = 0;

  // Plays every drive channel together from the rig's rest state and returns every measured
  // channel. options.noise_stream as for Plant::Play (same stream, same drive: bit-identical).
  // @throws std::invalid_argument "drive refused: <channel name>: ..." if any column fails
  //         core::CheckDrive against its channel's limits, if drives has not
  //         drive_channels().size() columns, or if the plant's motion guard predicts that some
  //         actuator would leave its limits. A refused drive is never played, not even in part.
  virtual MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                    const PlayOptions& options) = 0;
};

// The check every MultiChannelPlant::Play makes before anything is played: the column count,
// then core::CheckDrive from rest on every column against its channel's limits.
// @throws std::invalid_argument "drive refused: <channel name>: <the verdict's message>".
void RequireSafeDrives(const Eigen::MatrixXd& drives, double sample_rate_hz,
                       double expected_rate_hz, const std::vector<DriveChannel>& channels);

// A single-actuator Plant seen as a MultiChannelPlant: one drive channel ("drive", the plant's
// limits) and one response channel ("displacement", the plant's measurement noise).
class SingleChannelAdapter final : public MultiChannelPlant {
 public:
  // @pre plant != nullptr.
  explicit SingleChannelAdapter(std::shared_ptr<Plant> plant);

  const std::string& rig_id() const override { return plant_->rig_id(); }
  double sample_rate_hz() const override { return plant_->sample_rate_hz(); }
  const std::vector<DriveChannel>& drive_channels() const override { return drives_; }
  const std::vector<ResponseChannel>& response_channels() const override { return responses_; }
  MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                            const PlayOptions& options) override;

 private:
  std::shared_ptr<Plant> plant_;
  std::vector<DriveChannel> drives_;
  std::vector<ResponseChannel> responses_;
};

}  // namespace rigloop::rig_sim
