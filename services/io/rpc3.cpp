#include "services/io/rpc3.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "services/io/atomic_file.hpp"
#include "services/io/file_bytes.hpp"

namespace rigloop::services::io {
namespace {

constexpr std::size_t kBlockBytes = 512;
constexpr std::size_t kRecordBytes = 128;
constexpr std::size_t kKeyBytes = 32;
constexpr std::size_t kValueBytes = kRecordBytes - kKeyBytes;
// Bounds that keep a corrupted header from asking for absurd memory before the length check.
constexpr std::int64_t kMaxChannels = 4096;
constexpr std::int64_t kMaxBlocks = 1 << 20;

std::string Trimmed(std::string_view field) {
  field = field.substr(0, std::min(field.find('\0'), field.size()));
  const auto not_space = [](char c) { return !std::isspace(static_cast<unsigned char>(c)); };
  const auto begin = std::find_if(field.begin(), field.end(), not_space);
  const auto end = std::find_if(field.rbegin(), field.rend(), not_space).base();
  return begin < end ? std::string(begin, end) : std::string();
}

std::string ChannelKey(const char* key, std::size_t channel) {
  return std::string(key) + ".CHAN_" + std::to_string(channel + 1);
}

class HeaderReader {
 public:
  HeaderReader(std::vector<std::pair<std::string, std::string>> records, std::string source)
      : records_(std::move(records)), source_(std::move(source)) {}

  std::invalid_argument Error(const std::string& what) const {
    return std::invalid_argument(source_ + ": " + what);
  }
  const std::string* Find(std::string_view key) const {
    for (const auto& [k, v] : records_) {
      if (k == key) return &v;
    }
    return nullptr;
  }
  const std::string& Require(const std::string& key) const {
    const std::string* v = Find(key);
    if (v == nullptr) throw Error("required header key " + key + " is missing");
    return *v;
  }
  double Number(const std::string& key, const std::string& text) const {
    // strtod reads the Fortran-style 4.000000E-03 nCode writes; the whole value must be used.
    const std::string t = Trimmed(text);
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v)) {
      throw Error(key + " = '" + t + "' is not a number");
    }
    return v;
  }
  double RequireNumber(const std::string& key) const { return Number(key, Require(key)); }
  std::int64_t Integer(const std::string& key, const std::string& text) const {
    const std::string t = Trimmed(text);
    std::int64_t v = 0;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || ptr != t.data() + t.size()) {
      throw Error(key + " = '" + t + "' is not an integer");
    }
    return v;
  }
  std::int64_t RequireInteger(const std::string& key, std::int64_t min, std::int64_t max) const {
    const std::int64_t v = Integer(key, Require(key));
    if (v < min || v > max) {
      throw Error(key + " = " + std::to_string(v) + " is out of range (" + std::to_string(min) +
                  " .. " + std::to_string(max) + ")");
    }
    return v;
  }
  std::int64_t OptionalInteger(const std::string& key, std::int64_t fallback) const {
    const std::string* v = Find(key);
    return v == nullptr ? fallback : Integer(key, *v);
  }
  std::vector<std::pair<std::string, std::string>>& records() { return records_; }

 private:
  std::vector<std::pair<std::string, std::string>> records_;
  std::string source_;
};

// x[k] = scale * (the k-th int16 at p), k < count, bytes swapped when `swap`.
void DecodeShorts(const unsigned char* p, std::int64_t count, bool swap, double scale, double* x) {
  for (std::int64_t k = 0; k < count; ++k) {
    std::uint16_t bits;
    std::memcpy(&bits, p + 2 * k, 2);
    if (swap) bits = static_cast<std::uint16_t>((bits >> 8) | (bits << 8));
    x[k] = static_cast<std::int16_t>(bits) * scale;
  }
}

// x[k] = the k-th IEEE float at p, k < count; returns the index of the first non-finite value
// (x is filled up to it), or count.
std::int64_t DecodeFloats(const unsigned char* p, std::int64_t count, bool swap, double* x) {
  for (std::int64_t k = 0; k < count; ++k) {
    std::uint32_t bits;
    std::memcpy(&bits, p + 4 * k, 4);
    if (swap) bits = __builtin_bswap32(bits);
    // Exponent all ones: inf or NaN.
    if ((bits & 0x7f800000u) == 0x7f800000u) return k;
    float v;
    std::memcpy(&v, &bits, 4);
    x[k] = v;
  }
  return count;
}

template <class T>
void Store(T v, Rpc3ByteOrder order, std::string& out) {
  std::array<unsigned char, sizeof(T)> b;
  std::memcpy(b.data(), &v, sizeof(T));
  const bool native_little = std::endian::native == std::endian::little;
  if ((order == Rpc3ByteOrder::kLittleEndian) != native_little) std::reverse(b.begin(), b.end());
  out.append(reinterpret_cast<const char*>(b.data()), b.size());
}

}  // namespace

const std::string* Rpc3TimeHistory::Find(std::string_view key) const {
  for (const auto& [k, v] : records) {
    if (k == key) return &v;
  }
  return nullptr;
}

Rpc3TimeHistory ParseRpc3(std::string_view bytes, const std::string& source) {
  const auto error = [&source](const std::string& what) {
    return std::invalid_argument(source + ": " + what);
  };
  if (bytes.size() < kBlockBytes) {
    throw error("not an RPC III file: " + std::to_string(bytes.size()) +
                " bytes, shorter than one 512-byte header block");
  }
  const auto record = [&bytes](std::size_t i) {
    const std::string_view r = bytes.substr(i * kRecordBytes, kRecordBytes);
    return std::pair<std::string, std::string>(Trimmed(r.substr(0, kKeyBytes)),
                                               Trimmed(r.substr(kKeyBytes, kValueBytes)));
  };
  const char* const first[] = {"FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS"};
  std::vector<std::pair<std::string, std::string>> head;
  for (std::size_t i = 0; i < 3; ++i) {
    head.push_back(record(i));
    if (head.back().first != first[i]) {
      throw error("not an RPC III file: header record " + std::to_string(i + 1) + " is '" +
                  head.back().first + "', expected " + first[i]);
    }
  }
  HeaderReader probe(head, source);
  const std::int64_t blocks = probe.RequireInteger("NUM_HEADER_BLOCKS", 1, kMaxBlocks);
  const std::int64_t params = probe.RequireInteger("NUM_PARAMS", 3, 4 * blocks);
  const std::size_t header_bytes = static_cast<std::size_t>(blocks) * kBlockBytes;
  if (header_bytes > bytes.size()) {
    throw error("the header claims " + std::to_string(blocks) + " blocks (" +
                std::to_string(header_bytes) + " bytes) but the file has " +
                std::to_string(bytes.size()) + " bytes");
  }
  std::vector<std::pair<std::string, std::string>> records;
  for (std::size_t i = 0; i < static_cast<std::size_t>(params); ++i) {
    auto r = record(i);
    if (r.first.empty()) throw error("header record " + std::to_string(i + 1) + " has no key");
    for (const auto& existing : records) {
      if (existing.first == r.first) throw error("header key " + r.first + " appears twice");
    }
    records.push_back(std::move(r));
  }
  HeaderReader h(std::move(records), source);

  Rpc3TimeHistory out;
  const std::string format = h.Require("FORMAT");
  if (format == "BINARY" || format == "BINARY_IEEE_LITTLE_END") {
    out.byte_order = Rpc3ByteOrder::kLittleEndian;
  } else if (format == "BINARY_IEEE_BIG_END") {
    out.byte_order = Rpc3ByteOrder::kBigEndian;
  } else {
    throw error("FORMAT " + format +
                " is not supported (BINARY, BINARY_IEEE_LITTLE_END, BINARY_IEEE_BIG_END)");
  }
  const std::string* data_type = h.Find("DATA_TYPE");
  if (data_type == nullptr || *data_type == "SHORT_INTEGER") {
    out.data_type = Rpc3DataType::kShortInteger;
  } else if (*data_type == "FLOATING_POINT") {
    out.data_type = Rpc3DataType::kFloatingPoint;
  } else {
    throw error("DATA_TYPE " + *data_type + " is not supported (SHORT_INTEGER, FLOATING_POINT)");
  }
  const std::int64_t channels = h.RequireInteger("CHANNELS", 1, kMaxChannels);
  out.delta_t_s = h.RequireNumber("DELTA_T");
  if (!(out.delta_t_s > 0)) throw error("DELTA_T must be > 0");
  constexpr std::int64_t kMaxPoints = std::int64_t{1} << 31;
  out.pts_per_frame = h.RequireInteger("PTS_PER_FRAME", 1, kMaxPoints);
  out.pts_per_group = h.RequireInteger("PTS_PER_GROUP", 1, kMaxPoints);
  out.frames = h.RequireInteger("FRAMES", 1, kMaxPoints);
  const std::int64_t half = h.OptionalInteger("HALF_FRAMES", 0);
  if (const std::string* tt = h.Find("TIME_TYPE")) out.time_type = *tt;
  const std::int64_t points = out.frames * out.pts_per_frame + (half != 0 ? out.pts_per_frame / 2 : 0);
  if (points > kMaxPoints) throw error("FRAMES x PTS_PER_FRAME = " + std::to_string(points) +
                                       " samples per channel is beyond 2^31");
  const std::int64_t groups = (points + out.pts_per_group - 1) / out.pts_per_group;
  const std::size_t value_bytes = out.data_type == Rpc3DataType::kShortInteger ? 2 : 4;
  // In long double-free 64-bit arithmetic: groups x group x channels x 4 < 2^31 x 2 x 4096 x 4.
  const std::uint64_t data_bytes = static_cast<std::uint64_t>(groups) *
                                   static_cast<std::uint64_t>(out.pts_per_group) *
                                   static_cast<std::uint64_t>(channels) * value_bytes;
  if (header_bytes + data_bytes > bytes.size()) {
    throw error("truncated: the header describes " + std::to_string(channels) + " channels x " +
                std::to_string(points) + " samples (" + std::to_string(data_bytes) +
                " data bytes after the header) but the file has " +
                std::to_string(bytes.size() - header_bytes));
  }
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data()) + header_bytes;
  out.channels.resize(static_cast<std::size_t>(channels));
  for (std::size_t c = 0; c < out.channels.size(); ++c) {
    Rpc3Channel& ch = out.channels[c];
    if (const std::string* v = h.Find(ChannelKey("DESC", c))) ch.description = *v;
    if (const std::string* v = h.Find(ChannelKey("UNITS", c))) ch.units = *v;
    const std::string scale_key = ChannelKey("SCALE", c);
    if (out.data_type == Rpc3DataType::kShortInteger) {
      ch.scale = h.RequireNumber(scale_key);
    } else if (const std::string* v = h.Find(scale_key)) {
      ch.scale = h.Number(scale_key, *v);
    }
    if (const std::string* v = h.Find(ChannelKey("UPPER_LIMIT", c))) {
      ch.upper_limit = h.Number(ChannelKey("UPPER_LIMIT", c), *v);
    }
    if (const std::string* v = h.Find(ChannelKey("LOWER_LIMIT", c))) {
      ch.lower_limit = h.Number(ChannelKey("LOWER_LIMIT", c), *v);
    }
    ch.values.resize(points);
  }
  // Group by group, each channel's run of the group decoded in one loop (the layout is
  // [group][channel][point]). A non-finite float is reported at the earliest sample, and at
  // the lowest channel among those of that sample, as a sample-by-sample reading would.
  const bool swap = (out.byte_order == Rpc3ByteOrder::kLittleEndian) !=
                    (std::endian::native == std::endian::little);
  for (std::int64_t g = 0; g < groups; ++g) {
    const std::int64_t t0 = g * out.pts_per_group;
    const std::int64_t count = std::min(out.pts_per_group, points - t0);
    std::int64_t bad_t = points, bad_c = 0;
    for (std::size_t c = 0; c < out.channels.size(); ++c) {
      const unsigned char* p =
          data + (static_cast<std::uint64_t>(g) * static_cast<std::uint64_t>(channels) + c) *
                     static_cast<std::uint64_t>(out.pts_per_group) * value_bytes;
      Rpc3Channel& ch = out.channels[c];
      double* x = ch.values.data() + t0;
      if (out.data_type == Rpc3DataType::kShortInteger) {
        DecodeShorts(p, count, swap, ch.scale, x);
      } else {
        const std::int64_t k = DecodeFloats(p, count, swap, x);
        if (k < count && t0 + k < bad_t) {
          bad_t = t0 + k;
          bad_c = static_cast<std::int64_t>(c);
        }
      }
    }
    if (bad_t < points) {
      throw error("channel " + std::to_string(bad_c + 1) + " sample " + std::to_string(bad_t + 1) +
                  " is not finite");
    }
  }
  out.records = std::move(h.records());
  return out;
}

Rpc3TimeHistory ReadRpc3(const std::string& path) {
  return ParseRpc3(ReadFileBytes(path).view(), path);
}

namespace {

std::string Formatted(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.9E", v);
  return text;
}

std::int64_t LargestDivisorUpTo(std::int64_t n, std::int64_t limit) {
  for (std::int64_t d = std::min(n, limit); d > 1; --d) {
    if (n % d == 0) return d;
  }
  return 1;
}

// The keys SerializeRpc3 writes itself; any other record of the input is kept.
bool WrittenHere(const std::string& key) {
  static const char* const fixed[] = {
      "FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS", "FILE_TYPE", "TIME_TYPE", "DELTA_T",
      "CHANNELS", "PTS_PER_FRAME", "PTS_PER_GROUP", "FRAMES", "HALF_FRAMES", "DATA_TYPE",
      "INT_FULL_SCALE", "PARTITIONS", "PART.CHAN_1", "PART.NCHAN_1", "REPEATS", "BYPASS_FILTER"};
  for (const char* f : fixed) {
    if (key == f) return true;
  }
  static const char* const per_channel[] = {"DESC.CHAN_", "UNITS.CHAN_", "SCALE.CHAN_",
                                            "UPPER_LIMIT.CHAN_", "LOWER_LIMIT.CHAN_",
                                            "MAP.CHAN_", "NCODE_STAT1_CHAN_", "NCODE_STAT2_CHAN_"};
  for (const char* p : per_channel) {
    // Statistics of the old data would be wrong for the new data: dropped, not kept.
    if (key.rfind(p, 0) == 0) return true;
  }
  return false;
}

}  // namespace

std::string SerializeRpc3(const Rpc3TimeHistory& history, const Rpc3WriteOptions& options,
                          Rpc3WriteReport* report) {
  if (history.channels.empty()) throw std::invalid_argument("RPC III: no channel to write");
  const Eigen::Index n = history.samples();
  if (n == 0) throw std::invalid_argument("RPC III: the channels hold no samples");
  for (const Rpc3Channel& ch : history.channels) {
    if (ch.values.size() != n) throw std::invalid_argument("RPC III: channels differ in length");
    if (!ch.values.allFinite()) {
      throw std::invalid_argument("RPC III: channel '" + ch.description + "' holds NaN or inf");
    }
  }
  if (!(history.delta_t_s > 0) || !std::isfinite(history.delta_t_s)) {
    throw std::invalid_argument("RPC III: DELTA_T must be a positive number");
  }
  if (options.pts_per_frame < 0 || options.pts_per_group < 0) {
    throw std::invalid_argument("RPC III: PTS_PER_FRAME and PTS_PER_GROUP must be >= 0");
  }
  Rpc3WriteReport r;
  r.pts_per_frame = options.pts_per_frame > 0 ? options.pts_per_frame : LargestDivisorUpTo(n, 1024);
  r.frames = (n + r.pts_per_frame - 1) / r.pts_per_frame;
  const std::int64_t points = r.frames * r.pts_per_frame;
  r.padded_samples = points - n;
  r.pts_per_group = options.pts_per_group > 0
                        ? options.pts_per_group
                        : r.pts_per_frame * std::max<std::int64_t>(1, (2048 + r.pts_per_frame - 1) /
                                                                          r.pts_per_frame);
  const bool shorts = options.data_type == Rpc3DataType::kShortInteger;
  const std::size_t channels = history.channels.size();

  std::vector<std::pair<std::string, std::string>> records = {
      {"FORMAT", options.byte_order == Rpc3ByteOrder::kLittleEndian ? "BINARY_IEEE_LITTLE_END"
                                                                    : "BINARY_IEEE_BIG_END"},
      {"NUM_HEADER_BLOCKS", ""},  // filled in below
      {"NUM_PARAMS", ""},
      {"FILE_TYPE", "TIME_HISTORY"},
      {"TIME_TYPE", options.time_type},
      {"DELTA_T", Formatted(history.delta_t_s)},
      {"CHANNELS", std::to_string(channels)},
      {"PTS_PER_FRAME", std::to_string(r.pts_per_frame)},
      {"PTS_PER_GROUP", std::to_string(r.pts_per_group)},
      {"FRAMES", std::to_string(r.frames)},
      {"HALF_FRAMES", "0"},
      {"DATA_TYPE", shorts ? "SHORT_INTEGER" : "FLOATING_POINT"},
      {"INT_FULL_SCALE", std::to_string(kRpc3IntFullScale)},
      {"PARTITIONS", "1"},
      {"PART.CHAN_1", "1"},
      {"PART.NCHAN_1", std::to_string(channels)},
      {"REPEATS", "1"},
      {"BYPASS_FILTER", "0"},
  };
  r.scale.resize(channels);
  r.max_quantisation_error.resize(channels);
  for (std::size_t c = 0; c < channels; ++c) {
    const Rpc3Channel& ch = history.channels[c];
    const double peak = ch.values.cwiseAbs().maxCoeff();
    // The scale as the file will hold it (10 significant digits), so that the counts are
    // rounded with the very value a reader multiplies them by.
    r.scale[c] = std::strtod(Formatted(shorts && peak > 0 ? peak / kRpc3IntFullScale : 1.0).c_str(),
                             nullptr);
    records.emplace_back(ChannelKey("DESC", c), ch.description);
    records.emplace_back(ChannelKey("UNITS", c), ch.units);
    records.emplace_back(ChannelKey("SCALE", c), Formatted(r.scale[c]));
    records.emplace_back(ChannelKey("UPPER_LIMIT", c), Formatted(ch.upper_limit));
    records.emplace_back(ChannelKey("LOWER_LIMIT", c), Formatted(ch.lower_limit));
    records.emplace_back(ChannelKey("MAP", c), std::to_string(c + 1));
  }
  for (const auto& kept : history.records) {
    if (!WrittenHere(kept.first)) records.push_back(kept);
  }
  const std::size_t blocks = (records.size() + 3) / 4;
  records[1].second = std::to_string(blocks);
  records[2].second = std::to_string(records.size());

  std::string out;
  out.reserve(blocks * kBlockBytes +
              static_cast<std::size_t>((points + r.pts_per_group) * channels * 4));
  for (const auto& [key, value] : records) {
    if (key.size() > kKeyBytes) {
      throw std::invalid_argument("RPC III: header key '" + key + "' is longer than 32 characters");
    }
    if (value.size() > kValueBytes) {
      throw std::invalid_argument("RPC III: the value of " + key + " is longer than 96 characters");
    }
    out += key;
    out.append(kKeyBytes - key.size(), '\0');
    out += value;
    out.append(kValueBytes - value.size(), '\0');
  }
  out.append(blocks * kBlockBytes - out.size(), '\0');

  const std::int64_t groups = (points + r.pts_per_group - 1) / r.pts_per_group;
  for (std::int64_t g = 0; g < groups; ++g) {
    for (std::size_t c = 0; c < channels; ++c) {
      const Eigen::VectorXd& x = history.channels[c].values;
      for (std::int64_t k = 0; k < r.pts_per_group; ++k) {
        const std::int64_t t = g * r.pts_per_group + k;
        // Beyond the record: the last frame holds the last value, the last group is zeros.
        const double v = t < n ? x(t) : (t < points ? x(n - 1) : 0.0);
        if (shorts) {
          const double raw = std::clamp(std::round(v / r.scale[c]), -32768.0, 32767.0);
          if (t < n) {
            r.max_quantisation_error[c] =
                std::max(r.max_quantisation_error[c], std::abs(v - raw * r.scale[c]));
          }
          Store(static_cast<std::int16_t>(raw), options.byte_order, out);
        } else {
          const auto f = static_cast<float>(v);
          if (t < n) {
            r.max_quantisation_error[c] =
                std::max(r.max_quantisation_error[c], std::abs(v - static_cast<double>(f)));
          }
          Store(f, options.byte_order, out);
        }
      }
    }
  }
  if (report != nullptr) *report = r;
  return out;
}

Rpc3WriteReport WriteRpc3(const std::string& path, const Rpc3TimeHistory& history,
                          const Rpc3WriteOptions& options) {
  Rpc3WriteReport report;
  const std::string bytes = SerializeRpc3(history, options, &report);
  WriteFileAtomically(path, bytes);
  return report;
}

bool HasRpc3Extension(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  if (dot == std::string_view::npos || path.find('/', dot) != std::string_view::npos) return false;
  std::string ext(path.substr(dot + 1));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == "rsp" || ext == "drv" || ext == "tim" || ext == "rpc";
}

}  // namespace rigloop::services::io
