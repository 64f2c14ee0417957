// The file-exchange protocol (services/bridge/file_exchange.hpp): names, tickets, drive files
// written and read back in both formats, and the validation of response files: a good one is
// read in metres, and a truncated, wrong-rate, NaN, short, channel-less or wrongly-unitted one is
// refused in one line that names the file.
#include "services/bridge/file_exchange.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "services/io/rpc3.hpp"
#include "services/io/time_history.hpp"
#include "services/messages/drive_codec.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::bridge {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::AllNearAbs;

Eigen::VectorXd Wave(Eigen::Index n, double amplitude_m, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> phase(0.0, 6.28);
  const double p = phase(random);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double ramp = std::min(1.0, std::min(i, n - 1 - i) / 200.0);
    x[i] = amplitude_m * ramp * std::sin(2.0 * 3.14159265358979 * 3.0 * i / 1024.0 + p);
  }
  return x;
}

DriveRecord Drive(std::uint32_t iteration, Eigen::Index n = 2048) {
  DriveRecord drive;
  drive.rig_id = "rig-fx";
  drive.campaign_id = "fx campaign/1";
  drive.iteration = iteration;
  drive.kind = DriveKind::kCorrection;
  drive.noise_stream = 1003;
  drive.sample_rate_hz = 1024.0;
  drive.drive_m = Wave(n, 0.02, iteration);
  return drive;
}

ResponseExpectation Expect(Eigen::Index samples) {
  ResponseExpectation expectation;
  expectation.sample_rate_hz = 1024.0;
  expectation.samples = samples;
  return expectation;
}

// The one-line refusal of `path`, or "" if it was accepted.
std::string Refusal(const std::string& path, const ResponseExpectation& expectation) {
  try {
    ReadExchangeResponse(path, expectation);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(FileExchange, NamesCarryCampaignIterationAndChecksumAndParseBack) {
  const DriveRecord drive = Drive(7);
  const DriveTicket ticket = MakeTicket(drive, ExchangeFormat::kRpc3);
  EXPECT_EQ(ticket.stem.rfind("fx_campaign_1_i0007_", 0), 0u) << ticket.stem;
  EXPECT_EQ(ticket.stem.size(), std::string("fx_campaign_1_i0007_").size() + 8);
  EXPECT_EQ(ticket.drive_checksum, DriveChecksum(drive.drive_m));
  std::string stem;
  ExchangeFormat format = ExchangeFormat::kCsv;
  ASSERT_TRUE(ParseDriveFileName(DriveFileName(ticket.stem, ExchangeFormat::kRpc3), &stem, &format));
  EXPECT_EQ(stem, ticket.stem);
  EXPECT_EQ(format, ExchangeFormat::kRpc3);
  ASSERT_TRUE(ParseDriveFileName(DriveFileName(ticket.stem, ExchangeFormat::kCsv), &stem, &format));
  EXPECT_EQ(format, ExchangeFormat::kCsv);
  EXPECT_FALSE(ParseDriveFileName(ticket.stem + ".info", &stem, &format));
  EXPECT_FALSE(ParseDriveFileName(ticket.stem + ".drv.tmp.12.0", &stem, &format));
  EXPECT_FALSE(ParseDriveFileName(".hidden.drv", &stem, &format));
  // Another drive of the same iteration (the identification run and the first correction are
  // both iteration 0) gets another name.
  DriveRecord other = drive;
  other.drive_m *= 0.5;
  EXPECT_NE(MakeTicket(other, ExchangeFormat::kRpc3).stem, ticket.stem);

  const DriveTicket back = DriveTicket::Parse(ticket.Text(), "ticket");
  EXPECT_EQ(back.stem, ticket.stem);
  EXPECT_EQ(back.campaign_id, drive.campaign_id);
  EXPECT_EQ(back.iteration, 7u);
  EXPECT_EQ(back.noise_stream, 1003u);
  EXPECT_EQ(back.samples, 2048);
  EXPECT_EQ(back.drive_checksum, ticket.drive_checksum);
  EXPECT_EQ(back.kind, "correction");
  EXPECT_DOUBLE_EQ(back.sample_rate_hz, 1024.0);
  EXPECT_THROW(DriveTicket::Parse("stem: x\n", "t.info"), std::invalid_argument);
  EXPECT_THROW(ExchangeFormatFromString("xml"), std::invalid_argument);
}

TEST(FileExchange, DriveFilesRoundTripInBothFormats) {
  const ExchangeLayout layout(rigloop::testing::TempDir("fx_drive"));
  layout.Create();
  const DriveRecord drive = Drive(1);
  for (const ExchangeFormat format : {ExchangeFormat::kRpc3, ExchangeFormat::kCsv}) {
    const DriveTicket ticket = MakeTicket(drive, format);
    WriteExchangeDrive(layout, ticket, drive.drive_m);
    const std::string path = layout.outbox + "/" + DriveFileName(ticket.stem, format);
    ASSERT_TRUE(fs::exists(path));
    ASSERT_TRUE(fs::exists(layout.outbox + "/" + TicketFileName(ticket.stem)));
    const ExchangeDrive read = ReadExchangeDrive(path);
    EXPECT_DOUBLE_EQ(read.sample_rate_hz, 1024.0);
    // RPC III SHORT_INTEGER in mm: within half a count of the peak-scaled value.
    const double tolerance = format == ExchangeFormat::kRpc3
                                 ? 0.5 * drive.drive_m.cwiseAbs().maxCoeff() / io::kRpc3IntFullScale
                                 : 1e-12;
    EXPECT_TRUE(AllNearAbs(read.drive_m, drive.drive_m, tolerance * 1.0001)) << ToString(format);
    if (format == ExchangeFormat::kRpc3) {
      const io::Rpc3TimeHistory rpc3 = io::ReadRpc3(path);
      EXPECT_EQ(rpc3.time_type, "DRIVE");
      EXPECT_EQ(rpc3.channels.at(0).units, "mm");
    }
  }
  // Nothing but the files themselves: the temporaries stayed in tmp/bridge and were renamed.
  EXPECT_TRUE(fs::is_empty(layout.bridge_tmp));
}

TEST(FileExchange, AGoodResponseIsReadInMetres) {
  const ExchangeLayout layout(rigloop::testing::TempDir("fx_good"));
  layout.Create();
  const Eigen::VectorXd x = Wave(3000, 0.03, 5);
  const Eigen::VectorXd f = Wave(3000, 2000.0, 6);
  for (const ExchangeFormat format : {ExchangeFormat::kRpc3, ExchangeFormat::kCsv}) {
    WriteExchangeResponse(layout, "good", format, 1024.0, x, f);
    const std::string path = layout.inbox + "/" + ResponseFileName("good", format);
    ResponseExpectation expectation = Expect(3000);
    const ExchangeResponse response = ReadExchangeResponse(path, expectation);
    const double tolerance = format == ExchangeFormat::kRpc3 ? 0.5 * 0.03 / 32752 * 1.0001 : 1e-12;
    EXPECT_TRUE(AllNearAbs(response.displacement_m, x, tolerance));
    ASSERT_EQ(response.force_n.size(), 3000);
    EXPECT_TRUE(AllNearAbs(response.force_n, f, format == ExchangeFormat::kRpc3 ? 0.04 : 1e-8));
    EXPECT_FALSE(response.stroke_limit_hit);
    expectation.limits.stroke_m = 0.025;  // the response went beyond this one
    EXPECT_TRUE(ReadExchangeResponse(path, expectation).stroke_limit_hit);
  }
  EXPECT_TRUE(fs::is_empty(layout.controller_tmp));
}

TEST(FileExchange, BadResponseFilesAreRefusedNamingTheFile) {
  const ExchangeLayout layout(rigloop::testing::TempDir("fx_bad"));
  layout.Create();
  const Eigen::VectorXd x = Wave(2048, 0.01, 9);
  const Eigen::VectorXd f = Wave(2048, 100.0, 10);
  const std::string dir = layout.inbox + "/";

  // Truncated: a whole RPC III response cut in its data.
  WriteExchangeResponse(layout, "truncated", ExchangeFormat::kRpc3, 1024.0, x, f);
  const std::string truncated = dir + "truncated.rsp";
  fs::resize_file(truncated, fs::file_size(truncated) - 1000);
  // Wrong rate: recorded at 512 Hz.
  WriteExchangeResponse(layout, "rate", ExchangeFormat::kRpc3, 512.0, x, f);
  // Short: 2000 samples for a drive of 2048.
  WriteExchangeResponse(layout, "short", ExchangeFormat::kRpc3, 1024.0, x.head(2000),
                        f.head(2000));
  // NaN in a CSV response.
  {
    std::ofstream csv(dir + "nan_response.csv");
    csv << "t,displacement,force\n";
    for (int i = 0; i < 2048; ++i) {
      csv << i / 1024.0 << "," << (i == 700 ? std::string("nan") : std::to_string(x[i])) << ",0\n";
    }
  }
  // No displacement channel; a displacement in volts; a CSV without its t column.
  io::TimeHistory history;
  history.sample_rate_hz = 1024.0;
  history.names = {"force"};
  history.units = {"N"};
  history.values = f;
  io::WriteTimeHistory(dir + "nochannel.rsp", history);
  history.names = {"displacement"};
  history.units = {"V"};
  history.values = x;
  io::WriteTimeHistory(dir + "volts.rsp", history);
  {
    std::ofstream csv(dir + "untimed_response.csv");
    csv << "displacement\n";
    for (int i = 0; i < 2048; ++i) csv << x[i] << "\n";
  }

  const ResponseExpectation expectation = Expect(2048);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"truncated.rsp", "truncated"},
      {"rate.rsp", "sample rate 512 Hz"},
      {"short.rsp", "2000 samples for a drive of 2048"},
      {"nan_response.csv", "NaN"},
      {"nochannel.rsp", "no displacement channel 'displacement'"},
      {"volts.rsp", "'V', not a length unit"},
      {"untimed_response.csv", "no sample rate"},
  };
  for (const auto& [name, what] : cases) {
    const std::string message = Refusal(dir + name, expectation);
    EXPECT_NE(message.find("response file " + dir + name + " refused: "), std::string::npos)
        << name << ": " << message;
    EXPECT_NE(message.find(what), std::string::npos) << name << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace rigloop::services::bridge
