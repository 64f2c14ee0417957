#include "services/messages/drive_codec.hpp"

#include <cmath>
#include <span>

#include "core/checksum.hpp"

namespace rigloop::services {
namespace {

msg::DriveKind ToMessage(DriveKind kind) {
  switch (kind) {
    case DriveKind::kIdentification:
      return msg::DRIVE_IDENTIFICATION;
    case DriveKind::kCorrection:
      return msg::DRIVE_CORRECTION;
    case DriveKind::kVerification:
      return msg::DRIVE_VERIFICATION;
  }
  return msg::DRIVE_CORRECTION;
}

DriveKind FromMessage(msg::DriveKind kind) {
  switch (kind) {
    case msg::DRIVE_IDENTIFICATION:
      return DriveKind::kIdentification;
    case msg::DRIVE_CORRECTION:
      return DriveKind::kCorrection;
    case msg::DRIVE_VERIFICATION:
      return DriveKind::kVerification;
  }
  throw MessageRejected("unknown drive kind " + std::to_string(static_cast<int>(kind)));
}

std::uint64_t Checksum(const std::vector<double>& samples) {
  return core::SampleChecksum(std::span<const double>(samples.data(), samples.size()));
}

// Verifies the layout (channels x samples_per_channel == samples) and the checksum.
void Verify(const char* what, const std::string& campaign_id, std::uint32_t iteration,
            std::size_t channels, std::uint64_t samples_per_channel,
            const std::vector<double>& samples, std::uint64_t checksum) {
  const std::string id =
      std::string(what) + " (campaign " + campaign_id + ", iteration " + std::to_string(iteration) + ")";
  if (channels == 0) throw MessageRejected(id + " has no channels");
  // Divides rather than multiplies: a product can wrap around (2 channels of 2^63 + 1 samples
  // "match" 2 samples) and let a huge count through.
  if (samples.size() % channels != 0 || samples.size() / channels != samples_per_channel) {
    throw MessageRejected(id + " length mismatch: " + std::to_string(samples.size()) +
                          " samples for " + std::to_string(channels) + " channel(s) of " +
                          std::to_string(samples_per_channel));
  }
  if (Checksum(samples) != checksum) throw MessageRejected(id + " checksum mismatch");
}

// Channel names of a multi-channel record: none empty, none twice.
void RequireDistinctNames(const char* what, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw MessageRejected(std::string(what) + " has an unnamed channel");
    for (std::size_t j = 0; j < i; ++j) {
      if (names[j] == names[i]) {
        throw MessageRejected(std::string(what) + " names channel '" + names[i] + "' twice");
      }
    }
  }
}

bool SingleChannelResponse(const std::vector<std::string>& names) {
  return names == std::vector<std::string>{"displacement"} ||
         names == std::vector<std::string>{"displacement", "force"};
}

rig_sim::ChannelQuantity QuantityFromText(const std::string& rig_id, const std::string& text) {
  for (const auto quantity : {rig_sim::ChannelQuantity::kDisplacement,
                              rig_sim::ChannelQuantity::kForce,
                              rig_sim::ChannelQuantity::kAcceleration}) {
    if (rig_sim::ToString(quantity) == text) return quantity;
  }
  throw MessageRejected("rig info of " + rig_id + " is invalid: unknown channel quantity '" +
                        text + "'");
}

}  // namespace

const char* ToString(DriveKind kind) {
  switch (kind) {
    case DriveKind::kIdentification:
      return "identification";
    case DriveKind::kCorrection:
      return "correction";
    case DriveKind::kVerification:
      return "verification";
  }
  return "correction";
}

DriveKind DriveKindFromString(const std::string& text) {
  if (text == "identification") return DriveKind::kIdentification;
  if (text == "correction") return DriveKind::kCorrection;
  if (text == "verification") return DriveKind::kVerification;
  throw std::invalid_argument("unknown drive kind '" + text +
                              "' (expected identification, correction or verification)");
}

std::uint64_t DriveChecksum(const Eigen::VectorXd& drive_m) {
  return core::SampleChecksum(
      std::span<const double>(drive_m.data(), static_cast<std::size_t>(drive_m.size())));
}

ResponseRecord ResponseTo(const DriveRecord& drive, std::uint64_t drive_checksum) {
  ResponseRecord response;
  response.rig_id = drive.rig_id;
  response.campaign_id = drive.campaign_id;
  response.iteration = drive.iteration;
  response.kind = drive.kind;
  response.sample_rate_hz = drive.sample_rate_hz;
  response.drive_checksum = drive_checksum;
  return response;
}

std::uint64_t DriveChecksum(const DriveRecord& drive) {
  if (!drive.multi_channel()) return DriveChecksum(drive.drive_m);
  // Column-major N x n_d is channel-major: the message's samples in their order.
  return core::SampleChecksum(std::span<const double>(
      drive.channels_m.data(), static_cast<std::size_t>(drive.channels_m.size())));
}

ResponseRecord ResponseTo(const DriveRecord& drive) {
  return ResponseTo(drive, DriveChecksum(drive));
}

msg::DriveFile ToMessage(const DriveRecord& record) {
  msg::DriveFile message;
  message.rig_id(record.rig_id);
  message.campaign_id(record.campaign_id);
  message.iteration(record.iteration);
  message.kind(ToMessage(record.kind));
  message.noise_stream(record.noise_stream);
  message.sample_rate_hz(record.sample_rate_hz);
  if (record.multi_channel()) {
    if (record.channels_m.cols() != static_cast<Eigen::Index>(record.channel_names.size())) {
      throw std::invalid_argument("drive has " + std::to_string(record.channels_m.cols()) +
                                  " columns for " + std::to_string(record.channel_names.size()) +
                                  " channel names");
    }
    message.channel_names(record.channel_names);
    message.samples_per_channel(static_cast<std::uint64_t>(record.channels_m.rows()));
    message.samples().assign(record.channels_m.data(),
                             record.channels_m.data() + record.channels_m.size());
  } else {
    message.channel_names({"drive"});
    message.samples_per_channel(static_cast<std::uint64_t>(record.drive_m.size()));
    message.samples().assign(record.drive_m.data(),
                             record.drive_m.data() + record.drive_m.size());
  }
  message.checksum(Checksum(message.samples()));
  message.node_id(record.node_id);
  return message;
}

DriveRecord FromMessage(const msg::DriveFile& message) {
  Verify("drive", message.campaign_id(), message.iteration(), message.channel_names().size(),
         message.samples_per_channel(), message.samples(), message.checksum());
  DriveRecord record;
  record.rig_id = message.rig_id();
  record.campaign_id = message.campaign_id();
  record.iteration = message.iteration();
  record.kind = FromMessage(message.kind());
  record.noise_stream = message.noise_stream();
  record.sample_rate_hz = message.sample_rate_hz();
  if (message.channel_names() == std::vector<std::string>{"drive"}) {
    record.drive_m = Eigen::Map<const Eigen::VectorXd>(
        message.samples().data(), static_cast<Eigen::Index>(message.samples().size()));
  } else {
    RequireDistinctNames("drive", message.channel_names());
    record.channel_names = message.channel_names();
    record.channels_m = Eigen::Map<const Eigen::MatrixXd>(
        message.samples().data(), static_cast<Eigen::Index>(message.samples_per_channel()),
        static_cast<Eigen::Index>(message.channel_names().size()));
  }
  record.node_id = message.node_id();
  return record;
}

msg::Response ToMessage(const ResponseRecord& record) {
  msg::Response message;
  message.rig_id(record.rig_id);
  message.campaign_id(record.campaign_id);
  message.iteration(record.iteration);
  message.kind(ToMessage(record.kind));
  message.sample_rate_hz(record.sample_rate_hz);
  message.drive_checksum(record.drive_checksum);
  message.status().rejected(record.rejected);
  message.status().stroke_limit_hit(record.stroke_limit_hit);
  message.status().valve_saturated(record.valve_saturated);
  message.status().error(record.error);
  if (!record.channel_names.empty()) {
    if (record.channels.cols() != static_cast<Eigen::Index>(record.channel_names.size())) {
      throw std::invalid_argument("response has " + std::to_string(record.channels.cols()) +
                                  " columns for " + std::to_string(record.channel_names.size()) +
                                  " channel names");
    }
    message.channel_names(record.channel_names);
    message.samples_per_channel(static_cast<std::uint64_t>(record.channels.rows()));
    message.samples().assign(record.channels.data(),
                             record.channels.data() + record.channels.size());
    message.checksum(Checksum(message.samples()));
    return message;
  }
  const auto n = static_cast<std::size_t>(record.displacement_m.size());
  const bool has_force = record.force_n.size() > 0;
  if (has_force && static_cast<std::size_t>(record.force_n.size()) != n) {
    throw std::invalid_argument("response force and displacement lengths differ");
  }
  message.channel_names(has_force ? std::vector<std::string>{"displacement", "force"}
                                  : std::vector<std::string>{"displacement"});
  message.samples_per_channel(n);
  auto& samples = message.samples();
  samples.reserve(has_force ? 2 * n : n);
  samples.assign(record.displacement_m.data(), record.displacement_m.data() + n);
  if (has_force) samples.insert(samples.end(), record.force_n.data(), record.force_n.data() + n);
  message.checksum(Checksum(samples));
  return message;
}

ResponseRecord FromMessage(const msg::Response& message) {
  ResponseRecord record;
  record.rig_id = message.rig_id();
  record.campaign_id = message.campaign_id();
  record.iteration = message.iteration();
  record.kind = FromMessage(message.kind());
  record.sample_rate_hz = message.sample_rate_hz();
  record.drive_checksum = message.drive_checksum();
  record.rejected = message.status().rejected();
  record.stroke_limit_hit = message.status().stroke_limit_hit();
  record.valve_saturated = message.status().valve_saturated();
  record.error = message.status().error();
  const std::size_t channels = message.channel_names().size();
  Verify("response", message.campaign_id(), message.iteration(), channels,
         message.samples_per_channel(), message.samples(), message.checksum());
  const auto n = static_cast<Eigen::Index>(message.samples_per_channel());
  const double* data = message.samples().data();
  if (!SingleChannelResponse(message.channel_names())) {
    RequireDistinctNames("response", message.channel_names());
    record.channel_names = message.channel_names();
    record.channels =
        Eigen::Map<const Eigen::MatrixXd>(data, n, static_cast<Eigen::Index>(channels));
    return record;
  }
  record.displacement_m = Eigen::Map<const Eigen::VectorXd>(data, n);
  if (channels == 2) record.force_n = Eigen::Map<const Eigen::VectorXd>(data + n, n);
  return record;
}

msg::RigInfo ToMessage(const RigInfoRecord& record) {
  msg::RigInfo message;
  message.rig_id(record.rig_id);
  message.kind(record.kind);
  message.sample_rate_hz(record.sample_rate_hz);
  message.stroke_m(record.limits.stroke_m);
  message.velocity_m_s(record.limits.velocity_m_s);
  message.acceleration_m_s2(record.limits.acceleration_m_s2);
  message.force_n(record.limits.force_n);
  message.measurement_noise_rms_m(record.measurement_noise_rms_m);
  message.node_id(record.node_id);
  message.announced_ns(record.announced_ns);
  message.serving_campaign_id(record.serving_campaign_id);
  for (const rig_sim::DriveChannel& channel : record.drive_channels) {
    msg::DriveChannelInfo info;
    info.name(channel.name);
    info.stroke_m(channel.limits.stroke_m);
    info.velocity_m_s(channel.limits.velocity_m_s);
    info.acceleration_m_s2(channel.limits.acceleration_m_s2);
    info.force_n(channel.limits.force_n);
    message.drive_channels().push_back(info);
  }
  for (const rig_sim::ResponseChannel& channel : record.response_channels) {
    msg::ResponseChannelInfo info;
    info.name(channel.name);
    info.quantity(rig_sim::ToString(channel.quantity));
    info.noise_rms(channel.noise_rms);
    message.response_channels().push_back(info);
  }
  message.config_digest(record.config_digest);
  message.config_values(record.config_values);
  return message;
}

RigInfoRecord FromMessage(const msg::RigInfo& message) {
  RigInfoRecord record;
  record.rig_id = message.rig_id();
  record.kind = message.kind();
  record.sample_rate_hz = message.sample_rate_hz();
  record.limits.stroke_m = message.stroke_m();
  record.limits.velocity_m_s = message.velocity_m_s();
  record.limits.acceleration_m_s2 = message.acceleration_m_s2();
  record.limits.force_n = message.force_n();
  record.measurement_noise_rms_m = message.measurement_noise_rms_m();
  record.node_id = message.node_id();
  record.announced_ns = message.announced_ns();
  record.serving_campaign_id = message.serving_campaign_id();
  record.config_digest = message.config_digest();
  record.config_values = message.config_values();
  std::string error;
  if (!(record.measurement_noise_rms_m >= 0) || !std::isfinite(record.measurement_noise_rms_m)) {
    throw MessageRejected("rig info of " + record.rig_id +
                          " is invalid: measurement_noise_rms_m must be finite and >= 0");
  }
  if (!(record.sample_rate_hz > 0) || !record.limits.Validate(&error)) {
    throw MessageRejected("rig info of " + record.rig_id + " is invalid: " +
                          (error.empty() ? "sample rate must be > 0" : error));
  }
  std::vector<std::string> names;
  for (const msg::DriveChannelInfo& info : message.drive_channels()) {
    rig_sim::DriveChannel channel;
    channel.name = info.name();
    channel.limits.stroke_m = info.stroke_m();
    channel.limits.velocity_m_s = info.velocity_m_s();
    channel.limits.acceleration_m_s2 = info.acceleration_m_s2();
    channel.limits.force_n = info.force_n();
    if (!channel.limits.Validate(&error)) {
      throw MessageRejected("rig info of " + record.rig_id + " is invalid: drive channel '" +
                            channel.name + "': " + error);
    }
    names.push_back(channel.name);
    record.drive_channels.push_back(std::move(channel));
  }
  RequireDistinctNames(("rig info of " + record.rig_id + ": drive").c_str(), names);
  names.clear();
  for (const msg::ResponseChannelInfo& info : message.response_channels()) {
    rig_sim::ResponseChannel channel;
    channel.name = info.name();
    channel.quantity = QuantityFromText(record.rig_id, info.quantity());
    channel.noise_rms = info.noise_rms();
    if (!(channel.noise_rms >= 0) || !std::isfinite(channel.noise_rms)) {
      throw MessageRejected("rig info of " + record.rig_id + " is invalid: response channel '" +
                            channel.name + "': noise_rms must be finite and >= 0");
    }
    names.push_back(channel.name);
    record.response_channels.push_back(std::move(channel));
  }
  RequireDistinctNames(("rig info of " + record.rig_id + ": response").c_str(), names);
  if (record.drive_channels.empty() != record.response_channels.empty()) {
    throw MessageRejected("rig info of " + record.rig_id +
                          " is invalid: drive and response channels must both be given or both "
                          "be empty");
  }
  return record;
}

}  // namespace rigloop::services
