// RPC III time histories (services/io/rpc3): the real nCode file tests/data/rpc3/test1.rsp read
// exactly (checked against its own NCODE_STAT1 statistics), round trips of generated records
// through write and read in every layout, read-modify-write keeping unknown keys, and bad files
// refused with one line naming the file and the problem.
#include "services/io/rpc3.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/test_paths.hpp"

namespace rigloop::services::io {
namespace {

std::vector<double> Numbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string cell;
  while (std::getline(in, cell, ',')) out.push_back(std::stod(cell));
  return out;
}

TEST(Rpc3, ReadsTheNcodeFileAsItsOwnStatisticsSay) {
  const Rpc3TimeHistory h = ReadRpc3(testing::DataPath("rpc3/test1.rsp"));
  ASSERT_EQ(h.channels.size(), 5u);
  EXPECT_EQ(h.samples(), 2048);
  EXPECT_DOUBLE_EQ(h.delta_t_s, 4e-3);
  EXPECT_EQ(h.time_type, "RESPONSE");
  EXPECT_EQ(h.data_type, Rpc3DataType::kShortInteger);
  EXPECT_EQ(h.pts_per_group, 2048);
  EXPECT_EQ(h.channels[0].description, "FDO_54xLoc_sh");
  const std::vector<std::string> units = {"N", "m/s^2", "N", "N", "mm"};
  for (std::size_t c = 0; c < 5; ++c) {
    const Rpc3Channel& ch = h.channels[c];
    EXPECT_EQ(ch.units, units[c]) << c;
    const std::string* stat = h.Find("NCODE_STAT1_CHAN_" + std::to_string(c + 1));
    ASSERT_NE(stat, nullptr) << c;
    const std::vector<double> s = Numbers(*stat);  // max, min, mean, std, rms
    ASSERT_EQ(s.size(), 5u) << *stat;
    const double tol = ch.scale / 2;
    const Eigen::VectorXd& x = ch.values;
    const double n = static_cast<double>(x.size());
    // nCode computed its statistics before storing and scaled every channel's peak to 32768
    // counts, one beyond int16: the file holds 32767 there (raw max 32767 on all five channels),
    // so the stored max is one count below NCODE_STAT1's; the other figures agree to SCALE/2.
    EXPECT_NEAR(x.maxCoeff(), s[0] - ch.scale, tol) << ch.description;
    EXPECT_NEAR(x.maxCoeff() / ch.scale, 32767.0, 1e-6) << ch.description;
    EXPECT_NEAR(x.minCoeff(), s[1], tol) << ch.description;
    EXPECT_NEAR(x.mean(), s[2], tol) << ch.description;
    EXPECT_NEAR(std::sqrt(x.squaredNorm() / n), s[4], tol) << ch.description;
    // NCODE_STAT2: the 1-based positions of max and min.
    const std::vector<double> at = Numbers(*h.Find("NCODE_STAT2_CHAN_" + std::to_string(c + 1)));
    Eigen::Index imax = 0, imin = 0;
    x.maxCoeff(&imax);
    x.minCoeff(&imin);
    EXPECT_EQ(imax + 1, static_cast<Eigen::Index>(at[0])) << ch.description;
    EXPECT_EQ(imin + 1, static_cast<Eigen::Index>(at[1])) << ch.description;
  }
}

Rpc3TimeHistory Generated(Eigen::Index n, std::size_t channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Rpc3TimeHistory h;
  h.delta_t_s = 1.0 / 1024;
  for (std::size_t c = 0; c < channels; ++c) {
    Rpc3Channel ch;
    ch.description = "channel " + std::to_string(c + 1);
    ch.units = c == 0 ? "mm" : "N";
    ch.values.resize(n);
    const double gain = std::pow(10.0, static_cast<double>(c) - 1.0);
    for (Eigen::Index t = 0; t < n; ++t) ch.values(t) = gain * normal(rng);
    h.channels.push_back(std::move(ch));
  }
  return h;
}

struct Layout {
  Rpc3DataType type;
  Rpc3ByteOrder order;
  Eigen::Index samples;
  std::int64_t frame, group;  // 0: the writer's choice
};

class Rpc3RoundTrip : public ::testing::TestWithParam<Layout> {};

// SHORT_INTEGER: within SCALE/2 of the written value, SCALE = peak / 32752 and the report says
// the error it introduced; FLOATING_POINT: exact to float. Little- and big-endian; 3000 samples
// in frames of 1000 and groups of 2000 leave the last group padded, 4096 in 2048 do not.
TEST_P(Rpc3RoundTrip, ReadsBackWhatWasWritten) {
  const Layout l = GetParam();
  const Rpc3TimeHistory in = Generated(l.samples, 3, 11);
  Rpc3WriteOptions options;
  options.data_type = l.type;
  options.byte_order = l.order;
  options.pts_per_frame = l.frame;
  options.pts_per_group = l.group;
  options.time_type = "DRIVE";
  Rpc3WriteReport report;
  const std::string bytes = SerializeRpc3(in, options, &report);
  EXPECT_EQ(report.padded_samples, 0);
  const Rpc3TimeHistory out = ParseRpc3(bytes, "generated");
  ASSERT_EQ(out.channels.size(), 3u);
  ASSERT_EQ(out.samples(), l.samples);
  EXPECT_EQ(out.time_type, "DRIVE");
  EXPECT_EQ(out.byte_order, l.order);
  EXPECT_EQ(out.data_type, l.type);
  EXPECT_NEAR(out.delta_t_s, in.delta_t_s, 1e-15);
  for (std::size_t c = 0; c < 3; ++c) {
    const Eigen::VectorXd& x = in.channels[c].values;
    const Eigen::VectorXd& y = out.channels[c].values;
    EXPECT_EQ(out.channels[c].description, in.channels[c].description);
    EXPECT_EQ(out.channels[c].units, in.channels[c].units);
    const double err = (x - y).cwiseAbs().maxCoeff();
    if (l.type == Rpc3DataType::kShortInteger) {
      const double scale = x.cwiseAbs().maxCoeff() / kRpc3IntFullScale;
      EXPECT_NEAR(out.channels[c].scale, scale, 1e-8 * scale);  // as written, 10 digits
      EXPECT_LE(err, scale / 2 * (1 + 1e-9)) << c;
      EXPECT_NEAR(report.max_quantisation_error[c], err, 1e-9 * scale) << c;
      EXPECT_NEAR(y.cwiseAbs().maxCoeff(), x.cwiseAbs().maxCoeff(), scale / 2);
    } else {
      for (Eigen::Index t = 0; t < x.size(); ++t) {
        ASSERT_EQ(y(t), static_cast<double>(static_cast<float>(x(t)))) << c << " " << t;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Layouts, Rpc3RoundTrip,
    ::testing::Values(
        Layout{Rpc3DataType::kShortInteger, Rpc3ByteOrder::kLittleEndian, 3000, 1000, 2000},
        Layout{Rpc3DataType::kShortInteger, Rpc3ByteOrder::kBigEndian, 3000, 1000, 2000},
        Layout{Rpc3DataType::kShortInteger, Rpc3ByteOrder::kLittleEndian, 4096, 0, 0},
        Layout{Rpc3DataType::kFloatingPoint, Rpc3ByteOrder::kLittleEndian, 3000, 1000, 2000},
        Layout{Rpc3DataType::kFloatingPoint, Rpc3ByteOrder::kBigEndian, 4096, 0, 0},
        Layout{Rpc3DataType::kFloatingPoint, Rpc3ByteOrder::kBigEndian, 3000, 0, 0}));

// A record length the frame does not divide: the writer holds the last value to fill the frame
// and says how many samples it added.
TEST(Rpc3, AFrameThatDoesNotDivideTheRecordIsFilledWithTheLastValue) {
  const Rpc3TimeHistory in = Generated(1000, 1, 3);
  Rpc3WriteOptions options;
  options.pts_per_frame = 300;
  Rpc3WriteReport report;
  const Rpc3TimeHistory out = ParseRpc3(SerializeRpc3(in, options, &report), "padded");
  EXPECT_EQ(report.padded_samples, 200);
  ASSERT_EQ(out.samples(), 1200);
  const double last = out.channels[0].values(999);
  for (Eigen::Index t = 1000; t < 1200; ++t) EXPECT_EQ(out.channels[0].values(t), last);
}

// Read-modify-write keeps keys rigloop does not interpret, drops the statistics of the old data.
TEST(Rpc3, UnknownKeysSurviveAReadModifyWrite) {
  Rpc3TimeHistory h = ReadRpc3(testing::DataPath("rpc3/test1.rsp"));
  h.channels[0].values *= 2.0;
  const Rpc3TimeHistory again = ParseRpc3(SerializeRpc3(h, {}), "rewritten");
  ASSERT_NE(again.Find("OPERATION"), nullptr);
  EXPECT_EQ(*again.Find("OPERATION"), "nCode File Creation");
  ASSERT_NE(again.Find("DATE"), nullptr);
  EXPECT_EQ(again.Find("NCODE_STAT1_CHAN_1"), nullptr);
  EXPECT_EQ(again.channels[4].units, "mm");
  EXPECT_NEAR((again.channels[0].values - h.channels[0].values).cwiseAbs().maxCoeff(), 0.0,
              again.channels[0].scale / 2 * (1 + 1e-9));
}

std::string Test1Bytes() {
  std::ifstream in(testing::DataPath("rpc3/test1.rsp"), std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Replaces the value of header record `key` in the file's bytes.
std::string WithValue(std::string bytes, const std::string& key, const std::string& value) {
  for (std::size_t r = 0; r + 128 <= 18 * 512; r += 128) {
    if (bytes.compare(r, key.size(), key) == 0 && bytes[r + key.size()] == '\0') {
      std::memset(&bytes[r + 32], 0, 96);
      std::memcpy(&bytes[r + 32], value.data(), value.size());
      return bytes;
    }
  }
  ADD_FAILURE() << "no record " << key;
  return bytes;
}

std::string WithKey(std::string bytes, const std::string& old_key, const std::string& key) {
  for (std::size_t r = 0; r + 128 <= 18 * 512; r += 128) {
    if (bytes.compare(r, old_key.size(), old_key) == 0 && bytes[r + old_key.size()] == '\0') {
      std::memset(&bytes[r], 0, 32);
      std::memcpy(&bytes[r], key.data(), key.size());
      return bytes;
    }
  }
  ADD_FAILURE() << "no record " << old_key;
  return bytes;
}

std::string ParseError(const std::string& bytes) {
  try {
    ParseRpc3(bytes, "bad.rsp");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Rpc3, BadFilesGiveOneLineNamingTheFileAndTheProblem) {
  const std::string good = Test1Bytes();
  struct Case {
    std::string name, bytes, expect;
  };
  const std::vector<Case> cases = {
      {"empty", "", "shorter than one 512-byte header block"},
      {"not rpc", std::string(600, 'x'), "expected FORMAT"},
      {"truncated data", good.substr(0, good.size() - 1), "truncated"},
      {"header beyond file", good.substr(0, 9 * 512), "claims 18 blocks"},
      {"blocks not a number", WithValue(good, "NUM_HEADER_BLOCKS", "eighteen"), "not an integer"},
      {"too many params", WithValue(good, "NUM_PARAMS", "73"), "out of range"},
      {"no channels", WithValue(good, "CHANNELS", "0"), "CHANNELS = 0 is out of range"},
      {"channels not numeric", WithValue(good, "CHANNELS", "5x"), "CHANNELS = '5x'"},
      {"no delta t", WithKey(good, "DELTA_T", "DELTA_X"), "DELTA_T is missing"},
      {"delta t text", WithValue(good, "DELTA_T", "fast"), "DELTA_T = 'fast' is not a number"},
      {"zero frames", WithValue(good, "FRAMES", "0"), "FRAMES = 0"},
      {"more channels than data", WithValue(good, "CHANNELS", "6"), "truncated"},
      {"no scale", WithKey(good, "SCALE.CHAN_3", "SCALE.CHAN_9"), "SCALE.CHAN_3 is missing"},
      {"ascii", WithValue(good, "FORMAT", "ASCII"), "FORMAT ASCII is not supported"},
      {"repeated key", WithKey(good, "BYPASS_FILTER", "REPEATS"), "REPEATS appears twice"},
      {"huge frames", WithValue(good, "FRAMES", "999999999999"), "out of range"},
  };
  for (const Case& c : cases) {
    const std::string e = ParseError(c.bytes);
    EXPECT_EQ(e.rfind("bad.rsp: ", 0), 0u) << c.name << ": " << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << c.name << ": " << e;
  }
  EXPECT_EQ(ParseError(good), "") << "the unmodified file parses";
}

// FLOATING_POINT samples that are NaN or infinite are refused, named by the earliest sample and,
// among the channels of that sample, the lowest: whatever the grouping puts first in the file.
TEST(Rpc3, ANonFiniteFloatIsNamedByItsEarliestSampleAndChannel) {
  Rpc3TimeHistory h = Generated(3000, 3, 5);
  // Markers: values that occur once, replaced in the bytes by NaN or inf.
  h.channels[2].values(1200) = 1111.5;  // group 0 (points 0..2047), last channel
  h.channels[0].values(1500) = 2222.5;  // same group, first channel, later sample
  h.channels[1].values(2100) = 3333.5;  // group 1
  Rpc3WriteOptions options;
  options.data_type = Rpc3DataType::kFloatingPoint;
  options.pts_per_frame = 1000;
  options.pts_per_group = 2048;
  for (Rpc3ByteOrder order : {Rpc3ByteOrder::kLittleEndian, Rpc3ByteOrder::kBigEndian}) {
    options.byte_order = order;
    const std::string bytes = SerializeRpc3(h, options);
    const auto replaced = [&](std::string b, float marker, float by) {
      unsigned char m[4], r[4];
      std::memcpy(m, &marker, 4);
      std::memcpy(r, &by, 4);
      if (order == Rpc3ByteOrder::kBigEndian) {
        std::swap(m[0], m[3]), std::swap(m[1], m[2]), std::swap(r[0], r[3]), std::swap(r[1], r[2]);
      }
      const std::size_t at = b.find(std::string(reinterpret_cast<char*>(m), 4), 18 * 128);
      EXPECT_NE(at, std::string::npos);
      if (at != std::string::npos) std::memcpy(&b[at], r, 4);
      return b;
    };
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    EXPECT_EQ(ParseError(replaced(replaced(replaced(bytes, 1111.5f, nan), 2222.5f, inf), 3333.5f,
                                  nan)),
              "bad.rsp: channel 3 sample 1201 is not finite");
    EXPECT_EQ(ParseError(replaced(replaced(bytes, 2222.5f, -inf), 3333.5f, nan)),
              "bad.rsp: channel 1 sample 1501 is not finite");
    EXPECT_EQ(ParseError(replaced(bytes, 3333.5f, nan)), "bad.rsp: channel 2 sample 2101 is not finite");
    EXPECT_EQ(ParseError(bytes), "");
  }
}

TEST(Rpc3, ExtensionsNameTheFormat) {
  EXPECT_TRUE(HasRpc3Extension("road.rsp"));
  EXPECT_TRUE(HasRpc3Extension("dir.x/DRIVE.DRV"));
  EXPECT_TRUE(HasRpc3Extension("a.tim"));
  EXPECT_TRUE(HasRpc3Extension("a.rpc"));
  EXPECT_FALSE(HasRpc3Extension("a.csv"));
  EXPECT_FALSE(HasRpc3Extension("rsp"));
  EXPECT_FALSE(HasRpc3Extension("dir.rsp/file"));
}

}  // namespace
}  // namespace rigloop::services::io
