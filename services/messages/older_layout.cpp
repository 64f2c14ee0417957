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

// True if `cdr` has read every byte of `payload` (but for up to 3 bytes of padding to a 4-byte
// boundary, which RTPS may add to a sample's payload).
bool AtEnd(const Cdr& cdr, const eprosima::fastrtps::rtps::SerializedPayload_t& payload) {
  const std::size_t read_bytes = cdr.getSerializedDataLength();
  return read_bytes <= payload.length && payload.length - read_bytes < 4;
}

// Runs the readers of `groups` in turn over the payload, each the fields one append added, and
// is true as soon as the payload has been read exactly to its end after one of them (an older
// layout: the fields of the later groups stay at their defaults); false if it ends elsewhere or
// runs out of bytes.
template <class... Read>
bool ReadOneOfTheLayouts(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                         Read... groups) {
  try {
    FastBuffer buffer(reinterpret_cast<char*>(payload.data), payload.length);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    cdr.read_encapsulation();
    bool ended = false;
    const auto step = [&](auto& read) {
      if (ended) return;
      read(cdr);
      ended = AtEnd(cdr, payload);
    };
    (step(groups), ...);
    return ended;
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return false;
  }
}

}  // namespace

bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignRequest* out) {
  msg::CampaignRequest m;
  const auto before_channels = [&m](Cdr& cdr) {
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
  };
  const auto channels = [&m](Cdr& cdr) {
    std::string text;
    std::vector<std::string> names;
    cdr >> text;
    m.settings_schema(text);
    cdr >> names;
    m.reference_channels(names);
    cdr >> names;
    m.reference_units(names);
  };
  const bool ok = ReadOneOfTheLayouts(payload, before_channels, channels);
  if (ok) *out = std::move(m);
  return ok;
}

bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::CampaignStatus* out) {
  msg::CampaignStatus m;
  const auto before_channels = [&m](Cdr& cdr) {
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
  };
  const auto channels = [&m](Cdr& cdr) {
    std::vector<std::string> names;
    std::vector<double> figures;
    cdr >> names;
    m.channels(std::move(names));
    cdr >> figures;
    m.channel_rel_rms_error_percent(std::move(figures));
  };
  const bool ok = ReadOneOfTheLayouts(payload, before_channels, channels);
  if (ok) *out = std::move(m);
  return ok;
}

bool ReadOlderLayout(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     msg::RigInfo* out) {
  const auto limits = [](msg::RigInfo& m, Cdr& cdr) {
    std::string text;
    double number = 0.0;
    cdr >> text;
    m.rig_id(text);
    cdr >> text;
    m.kind(text);
    cdr >> number;
    m.sample_rate_hz(number);
    cdr >> number;
    m.stroke_m(number);
    cdr >> number;
    m.velocity_m_s(number);
    cdr >> number;
    m.acceleration_m_s2(number);
    cdr >> number;
    m.force_n(number);
  };
  const auto claim = [](msg::RigInfo& m, Cdr& cdr) {
    std::string text;
    std::uint64_t ns = 0;
    cdr >> text;
    m.node_id(text);
    cdr >> ns;
    m.announced_ns(ns);
    cdr >> text;
    m.serving_campaign_id(text);
  };
  // Before the channels (the limits, the noise, the claim), before the config digest (the
  // channels too), or before the config values (the digest too).
  msg::RigInfo noised;
  const auto before_channels = [&](Cdr& cdr) {
    limits(noised, cdr);
    double noise = 0.0;
    cdr >> noise;
    noised.measurement_noise_rms_m(noise);
    claim(noised, cdr);
  };
  const auto channels = [&](Cdr& cdr) {
    std::vector<msg::DriveChannelInfo> drives;
    std::vector<msg::ResponseChannelInfo> responses;
    cdr >> drives;
    noised.drive_channels(std::move(drives));
    cdr >> responses;
    noised.response_channels(std::move(responses));
  };
  const auto digest = [&](Cdr& cdr) {
    std::string text;
    cdr >> text;
    noised.config_digest(text);
  };
  if (ReadOneOfTheLayouts(payload, before_channels, channels, digest)) {
    *out = std::move(noised);
    return true;
  }
  // Before the noise: the limits, the claim.
  msg::RigInfo unnoised;
  if (ReadOneOfTheLayouts(payload, [&](Cdr& cdr) {
        limits(unnoised, cdr);
        claim(unnoised, cdr);
      })) {
    *out = std::move(unnoised);
    return true;
  }
  return false;
}

}  // namespace rigloop::services
