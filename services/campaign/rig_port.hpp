// How a campaign reaches its rig. In process, PlantRigPort plays drives on a rig_sim::Plant;
// in the process graph, DdsRigPort sends DriveFile samples to a rig node (the simulator or a
// controller bridge) and waits for the Response. The campaign logic sees only this interface,
// so the same code runs in both modes.
#pragma once

#include <memory>
#include <string>

#include "services/messages/records.hpp"

namespace rigloop::rig_sim {
class Plant;
class MultiChannelPlant;
}

namespace rigloop::services {

class RigPort {
 public:
  virtual ~RigPort() = default;
  // The rig's id, sample rate and limits (from the plant, or the rig node's RigInfo).
  virtual const RigInfoRecord& info() const = 0;
  // Plays one drive and returns the measured response. Blocking. A response with
  // rejected == true means the rig refused the drive and played nothing.
  // @throws std::runtime_error if the rig does not answer (after the port's own retries).
  virtual ResponseRecord Play(const DriveRecord& drive) = 0;
};

// RigPort over a Plant in this process (not owned; must outlive the port).
class PlantRigPort : public RigPort {
 public:
  PlantRigPort(rig_sim::Plant& plant, std::string kind);
  const RigInfoRecord& info() const override { return info_; }
  // Plays on the plant. A drive the plant refuses (beyond limits, wrong rate) comes back with
  // rejected == true and the plant's message, as a rig node would answer.
  ResponseRecord Play(const DriveRecord& drive) override;

 private:
  rig_sim::Plant& plant_;
  RigInfoRecord info_;
};

// The response a rig node or PlantRigPort sends for `drive` after playing it on `plant`: the
// one place that turns Plant::Play into a ResponseRecord.
ResponseRecord PlayOnPlant(rig_sim::Plant& plant, const DriveRecord& drive);

// RigPort over a MultiChannelPlant in this process (not owned; must outlive the port): info()
// names every drive channel with its limits and every response channel; Play takes a
// multi-channel drive (DriveRecord::channel_names, the plant's drive channels in their order)
// and answers every response channel. The rig node serves a road simulator through it.
class MultiChannelPlantRigPort : public RigPort {
 public:
  // `config_digest` and `config_values` are announced as RigInfo's (empty: none).
  MultiChannelPlantRigPort(rig_sim::MultiChannelPlant& plant, std::string kind,
                           std::string config_digest = {}, std::string config_values = {});
  const RigInfoRecord& info() const override { return info_; }
  // A drive the plant refuses (a channel beyond its limits, the motion guard, wrong channels)
  // comes back rejected with the plant's message.
  ResponseRecord Play(const DriveRecord& drive) override;

 private:
  rig_sim::MultiChannelPlant& plant_;
  RigInfoRecord info_;
};

// Why a rig node must not play `drive` on `rig` ("drive refused: ..."), or "" if it may: the
// one check of every drive before a sample of it is played. A single-channel rig: core::
// CheckDrive from rest against its limits; a multi-channel rig: the drive's channels must be the
// rig's drive channels in their order, then rig_sim::RequireSafeDrives (the check every
// MultiChannelPlant::Play makes in process) on every channel against its own limits.
std::string DriveRefusal(const DriveRecord& drive, const RigInfoRecord& rig);

}  // namespace rigloop::services
