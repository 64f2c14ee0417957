// A multi-channel plant seen through some of its drive channels: the campaign corrects the
// drives named, the others are held at 0 (mid-stroke, the actuator's rest) in every replay. How
// a campaign's `drives:` setting is carried out without the campaign knowing (docs/correction.md,
// "Several channels from the command line"). Every response channel stays visible.
#pragma once

#include <string>
#include <vector>

#include "rig_sim/multi_channel_plant.hpp"

namespace rigloop::services {

class DriveSubsetPlant final : public rig_sim::MultiChannelPlant {
 public:
  // @pre plant outlives this. @throws std::invalid_argument naming a drive channel the plant
  //      does not have, or an empty list.
  DriveSubsetPlant(rig_sim::MultiChannelPlant& plant, const std::vector<std::string>& drives);

  const std::string& rig_id() const override { return plant_.rig_id(); }
  double sample_rate_hz() const override { return plant_.sample_rate_hz(); }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override { return drives_; }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return plant_.response_channels();
  }
  // Plays `drives` (N x the channels named) with 0 on every other channel.
  // @throws as the plant's Play; std::invalid_argument for the wrong number of columns.
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override;

 private:
  rig_sim::MultiChannelPlant& plant_;
  std::vector<rig_sim::DriveChannel> drives_;
  std::vector<Eigen::Index> columns_;  // of the plant's drive channels, one per drives_
};

}  // namespace rigloop::services
