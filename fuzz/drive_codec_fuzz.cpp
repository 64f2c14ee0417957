// libFuzzer target: the drive, response and rig-info messages (services/messages/drive_codec):
// CDR deserialisation of the generated types, then FromMessage on whatever fields that gives.
// FromMessage must return a record that is consistent with the message or throw
// MessageRejected; the records must be usable (sizes as announced; a multi-channel drive or
// response in its named columns, a multi-channel rig info with both channel lists).
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/checksum.hpp"
#include "fuzz/cdr_input.hpp"
#include "services/messages/drive_codec.hpp"

namespace {

using namespace rigloop;

std::uint64_t Checksum(const std::vector<double>& samples) {
  return core::SampleChecksum(std::span<const double>(samples.data(), samples.size()));
}

void Drive(const fuzz::CdrInput& in) {
  msg::DriveFile message;
  if (!fuzz::Deserialize<msg::DriveFilePubSub>(in, &message)) return;
  if (in.repair_lengths()) message.samples_per_channel(message.samples().size());
  if (in.repair_checksum()) message.checksum(Checksum(message.samples()));
  try {
    const services::DriveRecord record = services::FromMessage(message);
    // One channel in drive_m, or several (named as in the message) in channels_m.
    const auto held = static_cast<std::size_t>(record.multi_channel() ? record.channels_m.size()
                                                                      : record.drive_m.size());
    if (held != message.samples().size()) __builtin_trap();
    if (record.multi_channel() &&
        (record.channel_names != message.channel_names() ||
         static_cast<std::size_t>(record.channels_m.cols()) != record.channel_names.size())) {
      __builtin_trap();
    }
  } catch (const services::MessageRejected&) {
  }
}

void Response(const fuzz::CdrInput& in) {
  msg::Response message;
  if (!fuzz::Deserialize<msg::ResponsePubSub>(in, &message)) return;
  const std::size_t channels = message.channel_names().size();
  if (in.repair_lengths() && channels > 0) {
    message.samples_per_channel(message.samples().size() / channels);
  }
  if (in.repair_checksum()) message.checksum(Checksum(message.samples()));
  try {
    const services::ResponseRecord record = services::FromMessage(message);
    if (!record.channel_names.empty()) {  // a multi-channel rig's response
      if (static_cast<std::size_t>(record.channels.rows()) != message.samples_per_channel() ||
          static_cast<std::size_t>(record.channels.cols()) != channels ||
          record.displacement_m.size() != 0) {
        __builtin_trap();
      }
      return;
    }
    const auto n = static_cast<std::size_t>(record.displacement_m.size());
    if (n != message.samples_per_channel()) __builtin_trap();
    if (record.force_n.size() != 0 && static_cast<std::size_t>(record.force_n.size()) != n) {
      __builtin_trap();
    }
  } catch (const services::MessageRejected&) {
  }
}

void RigInfo(const fuzz::CdrInput& in) {
  msg::RigInfo message;
  if (!fuzz::Deserialize<msg::RigInfoPubSub>(in, &message)) return;
  try {
    const services::RigInfoRecord record = services::FromMessage(message);
    if (!(record.sample_rate_hz > 0)) __builtin_trap();
    if (record.drive_channels.size() != message.drive_channels().size() ||
        record.response_channels.size() != message.response_channels().size() ||
        record.drive_channels.empty() != record.response_channels.empty()) {
      __builtin_trap();
    }
  } catch (const services::MessageRejected&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fuzz::CdrInput in = fuzz::Split(data, size);
  switch (in.type() % 3) {
    case 0: Drive(in); break;
    case 1: Response(in); break;
    default: RigInfo(in); break;
  }
  return 0;
}
