// Topic names and QoS profile names of the process graph (profiles: config/dds/qos.xml).
#pragma once

namespace rigloop::services::dds {

struct TopicSpec {
  const char* topic;
  const char* writer_profile;
  const char* reader_profile;
};

inline constexpr TopicSpec kDriveTopic{"rigloop/drive", "drive_writer", "drive_reader"};
inline constexpr TopicSpec kResponseTopic{"rigloop/response", "response_writer",
                                          "response_reader"};
inline constexpr TopicSpec kRigInfoTopic{"rigloop/rig_info", "rig_info_writer", "rig_info_reader"};
inline constexpr TopicSpec kIdentificationRequestTopic{
    "rigloop/identification_request", "identification_request_writer",
    "identification_request_reader"};
inline constexpr TopicSpec kModelTopic{"rigloop/model", "model_writer", "model_reader"};
inline constexpr TopicSpec kCampaignRequestTopic{"rigloop/campaign_request",
                                                 "campaign_request_writer",
                                                 "campaign_request_reader"};
inline constexpr TopicSpec kCampaignStatusTopic{"rigloop/campaign_status",
                                                "campaign_status_writer",
                                                "campaign_status_reader"};

}  // namespace rigloop::services::dds
