// libFuzzer target: the campaign request and status messages (services/messages/campaign_codec):
// CDR deserialisation of the generated types, FromMessage, and for a request that verifies the
// campaign settings it carries (config_yaml), which the corrector parses next. FromMessage must
// give a record or throw MessageRejected; the settings must parse or throw invalid_argument.
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>

#include "core/checksum.hpp"
#include "fuzz/cdr_input.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/multi_channel_campaign_config.hpp"
#include "services/messages/campaign_codec.hpp"

namespace {

using namespace rigloop;

void Request(const fuzz::CdrInput& in) {
  msg::CampaignRequest message;
  if (!fuzz::Deserialize<msg::CampaignRequestPubSub>(in, &message)) return;
  if (in.repair_lengths()) message.samples(message.reference().size());
  if (in.repair_checksum()) {
    message.checksum(core::SampleChecksum(
        std::span<const double>(message.reference().data(), message.reference().size())));
  }
  try {
    const services::CampaignRequestRecord record = services::FromMessage(message);
    const Eigen::Index samples =
        record.multi_channel() ? record.reference.size() : record.reference_m.size();
    if (static_cast<std::size_t>(samples) != message.samples()) __builtin_trap();
    if (record.multi_channel() &&
        static_cast<std::size_t>(record.reference.cols()) != record.reference_channels.size()) {
      __builtin_trap();
    }
    try {
      if (record.multi_channel()) {
        (void)services::ParseMultiChannelCampaignConfig(record.config_yaml, "<request>");
      } else {
        (void)services::ParseCampaignSettings(record.config_yaml, "<request>");
      }
    } catch (const std::invalid_argument&) {
    }
  } catch (const services::MessageRejected&) {
  }
}

void Status(const fuzz::CdrInput& in) {
  msg::CampaignStatus message;
  if (!fuzz::Deserialize<msg::CampaignStatusPubSub>(in, &message)) return;
  try {
    const services::CampaignStatusRecord record = services::FromMessage(message);
    (void)services::ToString(record.phase);
    (void)services::ToString(record.outcome);
  } catch (const services::MessageRejected&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fuzz::CdrInput in = fuzz::Split(data, size);
  if (in.type() % 2 == 0) {
    Request(in);
  } else {
    Status(in);
  }
  return 0;
}
