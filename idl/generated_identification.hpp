// Stable include names for the fastddsgen output (generated into the build tree at build time).
#pragma once

#include "rigloop_msgs/identification.h"
#include "rigloop_msgs/identificationPubSubTypes.h"

namespace rigloop::msg {
using IdentificationRequestPubSub = IdentificationRequestPubSubType;
using ModelUpdatePubSub = ModelUpdatePubSubType;
}  // namespace rigloop::msg
