// Conversion between the drive/response records and their DDS messages, with verification:
// a received sample whose length or checksum does not match is rejected, never used.
// A drive whose channel_names are ["drive"] is a single-channel drive (DriveRecord::drive_m),
// any other a multi-channel one (channel_names, channels_m); a response whose channel_names are
// ["displacement"] or ["displacement", "force"] is single-channel, any other multi-channel.
// Multi-channel names must be distinct and not empty.
#pragma once

#include <stdexcept>
#include <string>

#include "idl/generated_drive.hpp"
#include "services/messages/records.hpp"

namespace rigloop::services {

// Thrown when a received message fails verification (length, checksum, channel layout).
class MessageRejected : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Checksum of a drive as carried in DriveFile and echoed in Response::drive_checksum.
std::uint64_t DriveChecksum(const Eigen::VectorXd& drive_m);
// The same for a record: drive_m's, or a multi-channel drive's over its channel-major samples.
std::uint64_t DriveChecksum(const DriveRecord& drive);

// The response to `drive` before anything was measured: its rig, campaign, iteration, kind, rate
// and `drive_checksum` (DriveChecksum of the drive unless given), no samples, not rejected.
ResponseRecord ResponseTo(const DriveRecord& drive);
ResponseRecord ResponseTo(const DriveRecord& drive, std::uint64_t drive_checksum);

msg::DriveFile ToMessage(const DriveRecord& record);
// @throws MessageRejected naming the mismatch (sample count, channel layout or checksum).
DriveRecord FromMessage(const msg::DriveFile& message);

msg::Response ToMessage(const ResponseRecord& record);
// @throws MessageRejected naming the mismatch.
ResponseRecord FromMessage(const msg::Response& message);

msg::RigInfo ToMessage(const RigInfoRecord& record);
// @throws MessageRejected if the rate or the limits are not valid.
RigInfoRecord FromMessage(const msg::RigInfo& message);

}  // namespace rigloop::services
