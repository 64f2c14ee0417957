// Conversion between identification jobs/outcomes and their DDS messages
// (IdentificationRequest, ModelUpdate), with verification of the request's data.
#pragma once

#include "idl/generated_identification.hpp"
#include "services/campaign/identifier_port.hpp"
#include "services/messages/drive_codec.hpp"

namespace rigloop::services {

msg::IdentificationRequest ToMessage(const IdentificationJob& job);
// @throws MessageRejected if the lengths or the checksum do not match.
IdentificationJob FromMessage(const msg::IdentificationRequest& message);

msg::ModelUpdate ToMessage(const IdentificationOutcome& outcome, const std::string& rig_id,
                           const std::string& campaign_id, std::uint32_t request_id);
// @throws MessageRejected if a model's matrices do not fit their stated sizes.
IdentificationOutcome FromMessage(const msg::ModelUpdate& message);

}  // namespace rigloop::services
