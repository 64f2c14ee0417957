// Shared by the codec fuzz targets: a fuzz input as a DDS sample. Byte 0 holds flags (which
// message type, whether to repair the checksum and the length fields so the decoder's deeper
// checks are reached); the rest is the serialised payload, as it arrives from the network (CDR
// encapsulation header, then the generated type's fields), handed to the type support rigloop
// registers (services::dds::CheckedType over the generated PubSubType) as Fast DDS does on receipt.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "services/dds/checked_type.hpp"

namespace rigloop::fuzz {

struct CdrInput {
  std::uint8_t flags = 0;
  const std::uint8_t* payload = nullptr;
  std::size_t size = 0;

  bool repair_checksum() const { return flags & 0x10; }
  bool repair_lengths() const { return flags & 0x20; }
  unsigned type() const { return flags & 0x0f; }
};

inline CdrInput Split(const std::uint8_t* data, std::size_t size) {
  CdrInput in;
  if (size == 0) return in;
  in.flags = data[0];
  in.payload = data + 1;
  in.size = size - 1;
  return in;
}

// False when the payload does not decode (Fast DDS then drops the sample).
template <typename PubSub, typename Message>
bool Deserialize(const CdrInput& in, Message* message) {
  if (in.size == 0) return false;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(in.size));
  std::memcpy(payload.data, in.payload, in.size);
  payload.length = static_cast<std::uint32_t>(in.size);
  services::dds::CheckedType<PubSub> type;
  return type.deserialize(&payload, message);
}

// A seed: flags then the serialised message (codec_seeds.cpp).
template <typename PubSub, typename Message>
std::vector<std::uint8_t> Serialize(std::uint8_t flags, const Message& message) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(
      type.getSerializedSizeProvider(const_cast<Message*>(&message))());
  type.serialize(const_cast<Message*>(&message), &payload);
  std::vector<std::uint8_t> out{flags};
  out.insert(out.end(), payload.data, payload.data + payload.length);
  return out;
}

}  // namespace rigloop::fuzz
