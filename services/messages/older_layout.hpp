// The layouts older peers send of the message types that grew appended fields (idl/*.idl,
// "Appended"). A peer built before an append writes the fields above it only; fastddsgen's
// deserialize then runs out of bytes at the first appended field and Fast DDS drops the sample,
// so an older front end's request (or an older corrector's status) would never be read. These
// readers decode exactly that older layout, the appended fields left at their defaults (empty:
// a single-channel request or status), and refuse anything else. A newer sample read by an older
// peer needs nothing: its reader stops after the fields it knows.
#pragma once

#include <fastdds/rtps/common/SerializedPayload.h>

#include "idl/generated_campaign.hpp"
#include "idl/generated_drive.hpp"

namespace rigloop::services {

// True if `payload` is a CampaignRequest as written before settings_schema, reference_channels
// and reference_units, or before rig_yaml (the multi-channel layout), every byte of it read,
// decoded into `out`.
bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignRequest* out);
// True if `payload` is a CampaignStatus as written before channels and
// channel_rel_rms_error_percent, or before input_refused (the multi-channel layout), decoded
// into `out`.
bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignStatus* out);
// True if `payload` is a RigInfo as an older rig node writes it, decoded into `out`: the layout
// before config_values (the values then read empty, not announced), the one before
// config_digest (the digest then reads empty, not announced), the one before
// drive_channels and response_channels (a single-channel node of the build before the road
// simulators), or the one before measurement_noise_rms_m (that field was inserted after
// force_n, not appended: a layout of its own; the noise then reads 0, not known). The first
// layout, before node_id, announced_ns and serving_campaign_id, is not read: such a node keeps
// no claim and plays drives addressed to any node, so the one-campaign-per-rig rule cannot
// hold with it (docs/process_graph.md, "One campaign per rig"); it stays dropped.
bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::RigInfo* out);
// Every other type: no older layout.
template <class Message>
bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& /*payload*/,
                     Message* /*out*/) {
  return false;
}

}  // namespace rigloop::services
