// The type support every rigloop topic registers: the fastddsgen PubSubType with a deserialize
// that cannot throw. fastddsgen 2.3's deserialize catches only Fast CDR's NotEnoughMemoryException;
// a payload with a boolean byte other than 0 or 1, or an unknown encapsulation, throws
// BadParamException out of DataReader::take_next_sample and terminates the node (found by
// fuzz/drive_codec_fuzz.cpp). Such a sample is now refused like a truncated one: Fast DDS drops it.
// A payload too short for the type may be an older peer's layout of a type that grew appended
// fields (services/messages/older_layout.hpp): read as that, the appended fields left empty.
#pragma once

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

#include "services/messages/older_layout.hpp"

namespace rigloop::services::dds {

template <class PubSub>
class CheckedType final : public PubSub {
 public:
  // False, never an exception, for a payload that does not decode.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      if (PubSub::deserialize(payload, data)) return true;
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
    return ReadOlderLayout(*payload, static_cast<typename PubSub::type*>(data));
  }
};

}  // namespace rigloop::services::dds
