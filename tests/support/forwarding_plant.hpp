// A multi-channel plant that plays through another one, for the tests that watch what a campaign
// plays (how often, within which limits): every call forwarded, OnPlay shown each drive first.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rig_sim/multi_channel_plant.hpp"

namespace rigloop::testing {

class ForwardingPlant : public rig_sim::MultiChannelPlant {
 public:
  // @pre plant outlives this.
  explicit ForwardingPlant(rig_sim::MultiChannelPlant& plant) : plant_(plant) {}
  const std::string& rig_id() const override { return plant_.rig_id(); }
  double sample_rate_hz() const override { return plant_.sample_rate_hz(); }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override {
    return plant_.drive_channels();
  }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return plant_.response_channels();
  }
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override {
    OnPlay(drives, sample_rate_hz);
    return plant_.Play(drives, sample_rate_hz, options);
  }

 protected:
  virtual void OnPlay(const Eigen::MatrixXd& /*drives*/, double /*sample_rate_hz*/) {}

 private:
  rig_sim::MultiChannelPlant& plant_;
};

}  // namespace rigloop::testing
