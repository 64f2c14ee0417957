#include "services/messages/older_layout.hpp"

#include <cstdint>
#include <string>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

namespace rigloop::services {
namespace {

using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;

// Runs `read` over the payload; true if it read every byte without running out (but for up to
// 3 bytes of padding to a 4-byte boundary, which RTPS may add to a sample's payload).
template <class Read>
bool ReadExactly(const eprosima::fastrtps::rtps::SerializedPayload_t& payload, Read read) {
  try {
    FastBuffer buffer(reinterpret_cast<char*>(payload.data), payload.length);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    cdr.read_encapsulation();
    read(cdr);
    const std::size_t read_bytes = cdr.getSerializedDataLength();
    return read_bytes <= payload.length && payload.length - read_bytes < 4;
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;
  }
}

}  // namespace

bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignRequest* out) {
  msg::CampaignRequest m;
  const bool ok = ReadExactly(payload, [&m](Cdr& cdr) {
    std::string text;
    double number = 0.0;
    std::uint64_t count = 0;
    std::vector<double> samples;
    bool flag = false;
    cdr >> text;
    m.rig_id(text);
    cdr >> text;
    m.campaign_id(text);
    cdr >> number;
    m.sample_rate_hz(number);
    cdr >> count;
    m.samples(count);
    cdr >> samples;
    m.reference(std::move(samples));
    cdr >> count;
    m.checksum(count);
    cdr >> text;
    m.config_yaml(text);
    cdr >> text;
    m.output_dir(text);
    cdr >> flag;
    m.resume(flag);
    cdr >> text;
    m.model_json(text);
  });
  if (ok) *out = std::move(m);
  return ok;
}

bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignStatus* out) {
  msg::CampaignStatus m;
  const bool ok = ReadExactly(payload, [&m](Cdr& cdr) {
    std::string text;
    double number = 0.0;
    std::uint32_t value = 0;
    bool flag = false;
    cdr >> text;
    m.rig_id(text);
    cdr >> text;
    m.campaign_id(text);
    cdr >> value;
    m.phase(static_cast<msg::CampaignPhase>(value));
    cdr >> flag;
    m.finished(flag);
    cdr >> value;
    m.outcome(static_cast<msg::CampaignOutcome>(value));
    cdr >> value;
    m.iteration(value);
    cdr >> number;
    m.rel_rms_error_percent(number);
    cdr >> number;
    m.peak_error(number);
    cdr >> number;
    m.drive_peak(number);
    cdr >> flag;
    m.clipped(flag);
    cdr >> flag;
    m.rolled_back(flag);
    cdr >> value;
    m.rollbacks(value);
    cdr >> value;
    m.replays(value);
    cdr >> text;
    m.model_spec(text);
    cdr >> text;
    m.message(text);
    cdr >> text;
    m.summary_json(text);
  });
  if (ok) *out = std::move(m);
  return ok;
}

}  // namespace rigloop::services
