// A multi-channel rig over DDS, seen by the campaign as a rig_sim::MultiChannelPlant: the
// counterpart of DdsRigPort for a road simulator's rig node, so that RunMultiChannelCampaign
// runs unchanged against a rig in another process. Its channels, rate and limits come from the
// rig node's RigInfo; every drive is checked per channel by rig_sim::RequireSafeDrives (the
// check the in-process plant makes) before it is published, and again by the rig node before it
// is played. The transport's faults (a lost node, re-sends, stale answers) are DdsRigPort's.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/fwd.h>

#include "rig_sim/multi_channel_plant.hpp"
#include "rig_sim/road_simulator_config.hpp"
#include "services/campaign/dds_rig_port.hpp"

namespace rigloop::services {

class DdsMultiChannelPlant final : public rig_sim::MultiChannelPlant {
 public:
  // Waits for the rig node of options.rig_id (DdsRigPort's constructor).
  // @throws std::runtime_error as DdsRigPort's constructor does, or if the rig node announces a
  //         single-channel rig (no drive channels in its RigInfo).
  DdsMultiChannelPlant(dds::Participant& participant, const DdsRigPortOptions& options,
                       std::shared_ptr<spdlog::logger> log);

  const std::string& rig_id() const override { return port_.info().rig_id; }
  double sample_rate_hz() const override { return port_.info().sample_rate_hz; }
  const std::vector<rig_sim::DriveChannel>& drive_channels() const override {
    return port_.info().drive_channels;
  }
  const std::vector<rig_sim::ResponseChannel>& response_channels() const override {
    return port_.info().response_channels;
  }
  // Publishes the drive (iteration = the number of plays before it, kind identification for
  // the first and correction after; options.noise_stream travels with it) and waits for the
  // response.
  // @throws std::invalid_argument "drive refused: ..." if the drive fails RequireSafeDrives
  //         (nothing published) or the rig node refused it (its message: the same check, or
  //         the plant's motion guard); std::runtime_error if the rig gives no verified answer
  //         (DdsRigPort::Play) or answers other channels than it announced.
  rig_sim::MultiChannelResponse Play(const Eigen::MatrixXd& drives, double sample_rate_hz,
                                     const rig_sim::PlayOptions& options) override;

  const RigInfoRecord& info() const { return port_.info(); }
  int plays() const { return plays_; }
  int resends() const { return port_.resends(); }

 private:
  DdsRigPort port_;
  std::string campaign_id_;
  int plays_ = 0;
};

// The rig node a campaign reaches over DDS must be the rig of its rig file `local`: the same
// sample rate, drive channels (names, in order) with the same stroke, velocity and acceleration
// limits, and response channels (names, in order). `remote` is the node's RigInfo. The rig id
// and what RigInfo does not carry are RequireSameRigParameters'. The front end checks its --rig
// file with both (processes mode, --attach) and the multi-channel corrector node the request's
// rig_yaml, each before anything is written or played.
// @throws std::runtime_error "the rig node of 'ID' (node N) announces ... than the rig file
//         (the first difference, the node's value and the file's); refusing to play".
void RequireSameRig(const rig_sim::MultiChannelPlant& local, const RigInfoRecord& remote);

// The RigInfo kind of a road simulator's rig node (`rigloop node rig-sim` on a road rig file).
inline constexpr char kRoadSimKind[] = "road-sim";

// What RigInfo does not carry of the rig file `file`, after RequireSameRig: its rig id must be
// the node's (the node was found by the campaign's rig id; a file naming another rig would be
// kept in DIR/rig.yaml and resumed under that id), and when the node announces a config digest,
// every simulator parameter (RoadRigConfigDigest(file) equal to it). A node that announces none
// is a controller bridge, which has no simulator parameters: nothing more is compared; a
// road-sim node without one is of a build before the digest and is refused (update it).
// @throws std::runtime_error "the rig node of 'ID' (node N) announces ...; refusing to play",
//         naming the rig ids or both digests.
void RequireSameRigParameters(const rig_sim::RoadSimulatorConfig& file,
                              const RigInfoRecord& remote);

}  // namespace rigloop::services
