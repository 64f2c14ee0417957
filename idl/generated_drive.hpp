// Stable include names for the fastddsgen output (generated into the build tree at build time).
#pragma once

#include "rigloop_msgs/drive.h"
#include "rigloop_msgs/drivePubSubTypes.h"

namespace rigloop::msg {
using DriveFilePubSub = DriveFilePubSubType;
using ResponsePubSub = ResponsePubSubType;
using RigInfoPubSub = RigInfoPubSubType;
}  // namespace rigloop::msg
