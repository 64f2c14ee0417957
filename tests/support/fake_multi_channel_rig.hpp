// The coupled linear fake plant of fake_multi_channel_plant.hpp behind rig_sim's
// MultiChannelPlant interface, for the multi-channel campaign tests: drive channels "drive<i>",
// response channels "drive<i>.displacement" (the actuators' own displacement, = the drive) and
// then "response<i>" (the plant's coupled outputs, with its noise). Play refuses through
// rig_sim::RequireSafeDrives like every MultiChannelPlant; RefuseAttempt(k, channel) makes it also
// refuse the k-th call of Play as a rig's motion guard would (a drive within its limits refused).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "rig_sim/multi_channel_plant.hpp"
#include "tests/support/fake_multi_channel_plant.hpp"

namespace rigloop::testing {

class FakeMultiChannelRig final : public rig_sim::MultiChannelPlant {
 public:
  explicit FakeMultiChannelRig(FakeMultiChannelPlant plant) : plant_(std::move(plant)) {
    for (const correction::DriveChannelLimits& d : plant_.drives())
      drives_.push_back({d.name, d.limits});
    for (const auto& d : plant_.drives()) {
      responses_.push_back(
          {d.name + ".displacement", rig_sim::ChannelQuantity::kDisplacement, 0.0});
    }
    for (const std::string& r : plant_.responses()) {
      responses_.push_back({r, rig_sim::ChannelQuantity::kDisplacement, 0.0});
    }
  }

  const std::string& rig_id() const override { return id_; }
  double sample_rate_hz() const override { return plant_.sample_rate_hz(); }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override { return drives_; }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return responses_;
  }
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override {
    ++attempts_;
    rig_sim::RequireSafeDrives(drives, sample_rate_hz, plant_.sample_rate_hz(), drives_);
    if (attempts_ == refuse_attempt_) {
      throw std::invalid_argument("drive refused: " + refuse_channel_ +
                                  ": the fake motion guard refuses attempt " +
                                  std::to_string(attempts_));
    }
    rig_sim::MultiChannelResponse out;
    out.samples.resize(drives.rows(), drives.cols() + plant_.channels());
    out.samples.leftCols(drives.cols()) = drives;
    out.samples.rightCols(plant_.channels()) = plant_.Play(drives, options.noise_stream);
    ++plays_;
    return out;
  }

  // Play's k-th call (1: the first) throws "drive refused: <channel>: ..." and plays nothing.
  void RefuseAttempt(int k, std::string channel) {
    refuse_attempt_ = k;
    refuse_channel_ = std::move(channel);
  }

  FakeMultiChannelPlant& plant() { return plant_; }
  int plays() const { return plays_; }        // drives played
  int attempts() const { return attempts_; }  // calls of Play, refused ones included

 private:
  FakeMultiChannelPlant plant_;
  std::string id_ = "fake-multi";
  std::vector<rig_sim::DriveChannel> drives_;
  std::vector<rig_sim::ResponseChannel> responses_;
  int plays_ = 0;
  int attempts_ = 0;
  int refuse_attempt_ = 0;  // 0: never
  std::string refuse_channel_;
};

}  // namespace rigloop::testing
