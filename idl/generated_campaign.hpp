// Stable include names for the fastddsgen output (generated into the build tree at build time).
#pragma once

#include "rigloop_msgs/campaign.h"
#include "rigloop_msgs/campaignPubSubTypes.h"

namespace rigloop::msg {
using CampaignRequestPubSub = CampaignRequestPubSubType;
using CampaignStatusPubSub = CampaignStatusPubSubType;
}  // namespace rigloop::msg
