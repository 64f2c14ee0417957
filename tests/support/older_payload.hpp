// Payloads as an older peer's writer makes them, for the tests of the older-layout readers
// (services/messages/older_layout.hpp): the CDR encapsulation, then the fields `write` writes.
#pragma once

#include <cstring>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/rtps/common/SerializedPayload.h>

namespace rigloop::testing {

// `out` holds the encapsulation, then what `write` writes (at most 4096 bytes).
template <class Write>
void OlderPayload(Write write, eprosima::fastrtps::rtps::SerializedPayload_t* out) {
  std::vector<char> bytes(4096);
  eprosima::fastcdr::FastBuffer buffer(bytes.data(), bytes.size());
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  write(cdr);
  const auto length = static_cast<std::uint32_t>(cdr.getSerializedDataLength());
  out->reserve(length);
  std::memcpy(out->data, bytes.data(), length);
  out->length = length;
}

}  // namespace rigloop::testing
