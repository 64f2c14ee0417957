// RPC III time-history files (the format MTS RPC and nCode write and rig controllers play and
// record: .rsp, .drv, .tim, .rpc), read and written as MTS's "RPC III File Formats" lays them out:
//   header: NUM_HEADER_BLOCKS blocks of 512 bytes, each 4 records of 128 bytes (a 32-byte keyword
//           and a 96-byte value, NUL-padded ASCII); FORMAT, NUM_HEADER_BLOCKS and NUM_PARAMS are
//           the first three records, NUM_PARAMS records in all, the others in any order;
//   data:   group by group, each group PTS_PER_GROUP samples of channel 1, then of channel 2, ...;
//           the last group zero-padded; FRAMES x PTS_PER_FRAME (+ PTS_PER_FRAME / 2 with
//           HALF_FRAMES 1) samples per channel.
// FORMAT BINARY and BINARY_IEEE_LITTLE_END are little-endian, BINARY_IEEE_BIG_END big-endian
// (ASCII is refused). DATA_TYPE SHORT_INTEGER (the default when absent): int16, engineering
// value = raw x SCALE.CHAN_n; FLOATING_POINT: IEEE float32 in engineering units.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace rigloop::services::io {

enum class Rpc3DataType { kShortInteger, kFloatingPoint };
enum class Rpc3ByteOrder { kLittleEndian, kBigEndian };

// The full scale of a SHORT_INTEGER file when INT_FULL_SCALE is absent (MTS's default): a
// channel's peak is written as +-32752, leaving headroom below the int16 limit.
inline constexpr int kRpc3IntFullScale = 32752;

struct Rpc3Channel {
  std::string description;   // DESC.CHAN_n
  std::string units;         // UNITS.CHAN_n, as written ("mm", "N", "m/s^2")
  double scale = 1.0;        // SCALE.CHAN_n (SHORT_INTEGER: engineering value per count)
  double upper_limit = 1.0;  // UPPER_LIMIT.CHAN_n, LOWER_LIMIT.CHAN_n (as in the file)
  double lower_limit = -1.0;
  Eigen::VectorXd values;    // engineering units, one per sample
};

struct Rpc3TimeHistory {
  double delta_t_s = 0.0;         // DELTA_T
  std::string time_type;          // TIME_TYPE: DRIVE, RESPONSE, ... (empty if absent)
  std::vector<Rpc3Channel> channels;
  // Every header record as read, in file order. A writer keeps the ones it does not write
  // itself (unknown keys survive a read-modify-write); values as text.
  std::vector<std::pair<std::string, std::string>> records;
  // The layout as read (the writer chooses its own from Rpc3WriteOptions).
  Rpc3DataType data_type = Rpc3DataType::kShortInteger;
  Rpc3ByteOrder byte_order = Rpc3ByteOrder::kLittleEndian;
  std::int64_t pts_per_frame = 0, pts_per_group = 0, frames = 0;

  Eigen::Index samples() const { return channels.empty() ? 0 : channels.front().values.size(); }
  // The record's value, or nullptr.
  const std::string* Find(std::string_view key) const;
};

// Parses a whole file's bytes; `source` names it in messages.
// @throws std::invalid_argument "SOURCE: WHAT" (one line) for: fewer than 512 bytes, the first
//         three keys not FORMAT, NUM_HEADER_BLOCKS, NUM_PARAMS; a header that claims more blocks
//         or records than the file holds; a repeated key; a missing or non-numeric required key
//         (CHANNELS, DELTA_T, PTS_PER_FRAME, PTS_PER_GROUP, FRAMES, SCALE.CHAN_n for
//         SHORT_INTEGER); CHANNELS, PTS_PER_* or FRAMES < 1; an unknown FORMAT or DATA_TYPE;
//         data shorter than the header says (truncated); a non-finite FLOATING_POINT value.
Rpc3TimeHistory ParseRpc3(std::string_view bytes, const std::string& source);

// Reads and parses `path`. @throws std::invalid_argument "cannot read 'PATH'" or ParseRpc3's.
Rpc3TimeHistory ReadRpc3(const std::string& path);

struct Rpc3WriteOptions {
  Rpc3DataType data_type = Rpc3DataType::kShortInteger;
  Rpc3ByteOrder byte_order = Rpc3ByteOrder::kLittleEndian;
  // 0: the largest divisor of the sample count up to 1024, so no sample is added. Otherwise the
  // last frame is filled by holding the last value (the file is then longer than the record).
  std::int64_t pts_per_frame = 0;
  // 0: the smallest multiple of PTS_PER_FRAME of at least 2048 samples. Any value >= 1 works
  // (the last group is zero-padded).
  std::int64_t pts_per_group = 0;
  std::string time_type = "RESPONSE";  // DRIVE for drive files
};

struct Rpc3WriteReport {
  std::int64_t pts_per_frame = 0, pts_per_group = 0, frames = 0;
  Eigen::Index padded_samples = 0;  // samples added to fill the last frame
  // Per channel: the SCALE written and the largest |x - raw x SCALE| it introduced (<= SCALE/2
  // for SHORT_INTEGER; float rounding for FLOATING_POINT).
  std::vector<double> scale, max_quantisation_error;
};

// The bytes of an RPC III file holding `history` (its channels; the records it does not write
// itself are kept). SHORT_INTEGER: each channel's SCALE maps its peak to kRpc3IntFullScale.
// @throws std::invalid_argument for no channel, channels of different or zero length, a
//         non-finite value or DELTA_T, a key over 32 or a value over 96 characters.
std::string SerializeRpc3(const Rpc3TimeHistory& history, const Rpc3WriteOptions& options,
                          Rpc3WriteReport* report = nullptr);

// SerializeRpc3 written to `path` atomically (temporary file, then rename).
Rpc3WriteReport WriteRpc3(const std::string& path, const Rpc3TimeHistory& history,
                          const Rpc3WriteOptions& options = {});

// True if `path` ends in .rsp, .drv, .tim or .rpc (case-insensitive): the extensions of RPC III.
bool HasRpc3Extension(std::string_view path);

}  // namespace rigloop::services::io
