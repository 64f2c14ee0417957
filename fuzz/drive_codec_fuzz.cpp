// libFuzzer target: the drive, response and rig-info messages (services/messages/drive_codec):
// CDR deserialisation of the generated types, then FromMessage on whatever fields that gives.
// FromMessage must return a record that is consistent with the message or throw
// MessageRejected; the records must be usable (sizes as announced).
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
    if (static_cast<std::size_t>(record.drive_m.size()) != message.samples().size()) __builtin_trap();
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
