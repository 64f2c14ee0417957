// The drive-safety property, on every path that can move a rig: of many seeded random drives
// (steps, jumps from rest, alternating samples, ramps, chirps, filtered noise, wrong rates,
// values at the stroke limit and one LVDT quantisation step beyond), no drive the path accepts
// makes the simulated MSP25 exceed its stroke or velocity limit or touch an end stop; and every
// drive the path refuses is refused before a sample is played. The paths:
//   campaign   correction::MakeSafeDrive, then the campaign's check with its margin
//   simulate   services::cli::SimulateDrive (what `rigloop simulate` runs)
//   rig node   RigSimNode over real Fast DDS (loopback, domain 72), via DdsRigPort
// Tolerances: the true position and velocity of the trace (noise-free, at the output rate)
// against the configured limits, exactly.
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "core/drive_check.hpp"
#include "correction/drive_safety.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/dds_rig_port.hpp"
#include "services/cli/simulate.hpp"
#include "services/config/rig_config.hpp"
#include "services/dds/participant.hpp"
#include "services/logging.hpp"
#include "services/nodes/rig_sim_node.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

constexpr int kDrivesPerPath = 500;
constexpr double kPi = std::numbers::pi;

rig_sim::Msp25Config Rig() {
  return LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
}

struct RandomDrive {
  Eigen::VectorXd x;
  double rate_hz = 1024.0;
  std::string kind;
};

// Seeded drives of every kind the issue names, many near or beyond the limits.
class DriveGenerator {
 public:
  DriveGenerator(std::uint32_t seed, const rig_sim::Msp25Config& rig)
      : rng_(seed), rig_(rig), fs_(rig.rates.output_hz) {}

  RandomDrive Next() {
    const double s = rig_.limits.stroke_m, v = rig_.limits.velocity_m_s;
    const double q = 2.0 * rig_.transducers.displacement.range /
                     std::pow(2.0, rig_.transducers.displacement.bits);
    const auto n = static_cast<Eigen::Index>(Uniform(0.3, 1.5) * fs_);
    RandomDrive d;
    d.x = Eigen::VectorXd::Zero(n);
    const int kind = static_cast<int>(Uniform(0, 9));
    switch (kind) {
      case 0: {  // a step somewhere (from rest when at 0)
        d.kind = "step";
        const auto at = static_cast<Eigen::Index>(Uniform(0, 0.5) * n);
        d.x.tail(n - at).setConstant(Uniform(-1.05, 1.05) * s);
        break;
      }
      case 1:  // a constant drive: a jump from rest at sample 0
        d.kind = "jump from rest";
        d.x.setConstant(Uniform(-1.05, 1.05) * Pow10(-3, 0) * s);
        break;
      case 2: {  // alternating samples
        d.kind = "alternating";
        const double a = Uniform(0.0, 1.0) * Pow10(-4, 0) * s;
        for (Eigen::Index i = 0; i < n; ++i) d.x[i] = (i % 2 == 0 ? a : -a);
        break;
      }
      case 3: {  // a ramp at up to 1.1 x the velocity limit, held, back to rest at the end
        d.kind = "ramp";
        const double slope = Uniform(-1.1, 1.1) * v;
        const double top = Uniform(0.2, 1.05) * s;
        for (Eigen::Index i = 0; i < n; ++i) {
          const double t = static_cast<double>(std::min(i, n - 1 - i)) / fs_;
          d.x[i] = std::clamp(slope * t, -top, top);
        }
        break;
      }
      case 4: {  // a chirp up to 200 Hz, at an amplitude that may exceed the velocity limit
        d.kind = "chirp";
        const double f0 = Uniform(0.5, 20.0), f1 = Uniform(f0, 200.0);
        const double duration = static_cast<double>(n) / fs_;
        const double a = Uniform(0.05, 1.0) * std::min(s, 1.5 * v / (2 * kPi * f1));
        for (Eigen::Index i = 0; i < n; ++i) {
          const double t = static_cast<double>(i) / fs_;
          d.x[i] = a * std::sin(2 * kPi * (f0 * t + 0.5 * (f1 - f0) / duration * t * t));
        }
        if (Uniform(0, 1) < 0.7) correction::ApplyCosineTaper(d.x, n / 8);
        break;
      }
      case 5: {  // noise low-passed at 5-300 Hz (one-pole, twice), scaled near the limits
        d.kind = "filtered noise";
        std::normal_distribution<double> normal(0.0, 1.0);
        const double alpha = 1.0 - std::exp(-2 * kPi * Uniform(5.0, 300.0) / fs_);
        double y1 = 0, y2 = 0;
        for (Eigen::Index i = 0; i < n; ++i) {
          y1 += alpha * (normal(rng_) - y1);
          y2 += alpha * (y1 - y2);
          d.x[i] = y2;
        }
        correction::ApplyCosineTaper(d.x, n / 8);
        const core::DrivePeaks p = core::DrivePeaksOf(d.x, fs_, {});
        const double fit = std::min(s / p.stroke_m, v / p.velocity_m_s);
        d.x *= fit * Uniform(0.5, 1.05);
        break;
      }
      case 6: {  // a smooth excursion exactly to the stroke limit, or one quantisation step past
        d.kind = "at the stroke limit";
        const double peak = Uniform(0, 1) < 0.5 ? s : s + q;
        const double sign = Uniform(0, 1) < 0.5 ? -1.0 : 1.0;
        // Half a cosine bell slow enough for the velocity limit: 1.2 s or longer.
        const auto m = std::max<Eigen::Index>(n, static_cast<Eigen::Index>(1.2 * fs_));
        d.x.resize(m);
        for (Eigen::Index i = 0; i < m; ++i) {
          d.x[i] = sign * peak * 0.5 * (1 - std::cos(2 * kPi * static_cast<double>(i) / (m - 1)));
        }
        break;
      }
      case 7: {  // a slow sine sampled at a lower rate (64, 32, 16 or 8 Hz)
        d.kind = "wrong rate";
        d.rate_hz = 64.0 / std::pow(2.0, static_cast<int>(Uniform(0, 4)));
        const auto m = static_cast<Eigen::Index>(4 * d.rate_hz);
        d.x.resize(m);
        for (Eigen::Index i = 0; i < m; ++i) {
          d.x[i] = 0.005 * std::sin(2 * kPi * 0.5 * static_cast<double>(i) / d.rate_hz);
        }
        break;
      }
      default: {  // a velocity-limited square wave near the limits (fast reversals)
        d.kind = "slewed square";
        const double a = Uniform(0.3, 1.0) * s, slope = Uniform(0.5, 1.0) * v;
        const double period = Uniform(0.05, 0.5);
        double x = 0;
        for (Eigen::Index i = 0; i < n; ++i) {
          const double t = static_cast<double>(i) / fs_;
          const double target = (std::fmod(t, period) < period / 2 ? a : -a) *
                                (i > n - n / 4 ? 0.0 : 1.0);
          x += std::clamp(target - x, -slope / fs_, slope / fs_);
          d.x[i] = x;
        }
        break;
      }
    }
    return d;
  }

 private:
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng_); }
  double Pow10(double lo, double hi) { return std::pow(10.0, Uniform(lo, hi)); }

  std::mt19937 rng_;
  rig_sim::Msp25Config rig_;
  double fs_;
};

// What the rig did with an accepted drive, from the noise-free trace.
struct Excursion {
  double stroke_m = 0, velocity_m_s = 0;
  bool end_stop = false;
};

Excursion Of(const rig_sim::Msp25Trace& trace) {
  return {trace.position_m.cwiseAbs().maxCoeff(), trace.velocity_m_s.cwiseAbs().maxCoeff(),
          trace.response.stroke_limit_hit};
}

// Tallies one path's outcomes and asserts the property for each accepted drive.
struct Tally {
  int accepted = 0, refused = 0, guarded = 0;
  // A refusal: by the drive check, or by the simulated rig's motion guard.
  void Refused(const std::string& message) {
    ++refused;
    if (message.find("motion guard") != std::string::npos) ++guarded;
    EXPECT_EQ(message.rfind("drive refused: ", 0), 0u) << message;
  }
  double worst_stroke = 0, worst_velocity = 0;
  void Accepted(const Excursion& e, const rig_sim::Msp25Config& rig, const RandomDrive& d,
                int i) {
    ++accepted;
    worst_stroke = std::max(worst_stroke, e.stroke_m);
    worst_velocity = std::max(worst_velocity, e.velocity_m_s);
    EXPECT_LE(e.stroke_m, rig.limits.stroke_m) << "drive " << i << " (" << d.kind << ")";
    EXPECT_LE(e.velocity_m_s, rig.limits.velocity_m_s) << "drive " << i << " (" << d.kind << ")";
    EXPECT_FALSE(e.end_stop) << "drive " << i << " (" << d.kind << ")";
  }
  void Report(const char* path) const {
    std::printf("%s: %d accepted, %d refused (%d of them by the motion guard); worst |x| %.5f m, "
                "|v| %.4f m/s\n",
                path, accepted, refused, guarded, worst_stroke, worst_velocity);
    // The generator must exercise both outcomes, or the property says nothing.
    EXPECT_GT(accepted, kDrivesPerPath / 10) << path;
    EXPECT_GT(refused, kDrivesPerPath / 10) << path;
  }
};

TEST(DriveSafetyProperty, CampaignPathNeverPlaysAnUnsafeDrive) {
  const rig_sim::Msp25Config config = Rig();
  rig_sim::Msp25Rig rig(config);
  DriveGenerator generator(20261215, config);
  Tally tally;
  for (int i = 0; i < kDrivesPerPath; ++i) {
    const RandomDrive d = generator.Next();
    // The campaign's drives are made at the rig's rate; a wrong-rate drive never arises there,
    // so the generator's rate is taken as the rig's (the samples still are what they are).
    correction::DriveSafetyOptions safety;
    safety.taper_s = (i % 3 == 0) ? 0.0 : 0.05;
    safety.policy = static_cast<correction::SafetyPolicy>(i % 3);
    if (static_cast<Eigen::Index>(2 * correction::TaperSamples(safety.taper_s, 1024.0)) >
        d.x.size()) {
      safety.taper_s = 0.0;
    }
    const correction::SafeDrive safe = correction::MakeSafeDrive(d.x, 1024.0, config.limits, safety);
    core::DriveCheckOptions check;
    check.margin = safety.margin;
    if (safe.refused ||
        !core::CheckDrive(safe.drive_m, 1024.0, 1024.0, config.limits, check).accepted) {
      tally.Refused(safe.refused ? safe.message : "drive refused: by the campaign's check");
      continue;
    }
    try {
      tally.Accepted(Of(rig.PlayTrace(safe.drive_m, 1024.0, {})), config, d, i);
    } catch (const std::invalid_argument& e) {
      tally.Refused(e.what());
    }
  }
  tally.Report("campaign");
}

TEST(DriveSafetyProperty, SimulatePathNeverPlaysAnUnsafeDrive) {
  const rig_sim::Msp25Config config = Rig();
  DriveGenerator generator(20261216, config);
  Tally tally;
  for (int i = 0; i < kDrivesPerPath; ++i) {
    const RandomDrive d = generator.Next();
    try {
      const cli::SimulatedDrive played = cli::SimulateDrive(config, d.x, d.rate_hz, i % 2 == 0);
      tally.Accepted(Of(played.trace), config, d, i);
    } catch (const std::invalid_argument& e) {
      tally.Refused(e.what());
    }
  }
  tally.Report("simulate");
}

// A plant that records what the MSP25 did with each drive the node let through.
class TracingPlant final : public rig_sim::Plant {
 public:
  explicit TracingPlant(rig_sim::Msp25Config config) : rig_(std::move(config)) {}
  const std::string& rig_id() const override { return rig_.rig_id(); }
  double sample_rate_hz() const override { return rig_.sample_rate_hz(); }
  core::RigLimits limits() const override { return rig_.limits(); }
  rig_sim::PlantResponse Play(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                              const rig_sim::PlayOptions& options) override {
    const rig_sim::Msp25Trace trace = rig_.PlayTrace(drive_m, sample_rate_hz, options);
    last = Of(trace);
    ++played;
    return trace.response;
  }
  Excursion last;
  int played = 0;

 private:
  rig_sim::Msp25Rig rig_;
};

TEST(DriveSafetyProperty, RigNodePathNeverPlaysAnUnsafeDrive) {
  const rig_sim::Msp25Config config = Rig();
  dds::ParticipantOptions po;
  po.profile_file = rigloop::testing::SourcePath("config/dds/loopback.xml");
  po.domain_id = 72;
  po.name = "drive-safety-property node";
  dds::Participant node_participant(po);
  TracingPlant plant(config);
  RigSimNode node(node_participant, plant, "msp25-sim", Logger("property-rig"));
  std::thread serving([&node] { node.Run(); });
  po.name = "drive-safety-property campaign";
  dds::Participant campaign_participant(po);
  DdsRigPortOptions port_options;
  port_options.rig_id = config.rig_id;
  DdsRigPort port(campaign_participant, port_options, Logger("property-port"));

  DriveGenerator generator(20261217, config);
  Tally tally;
  for (int i = 0; i < kDrivesPerPath; ++i) {
    const RandomDrive d = generator.Next();
    DriveRecord drive;
    drive.rig_id = config.rig_id;
    drive.campaign_id = "drive-safety-property";
    drive.iteration = static_cast<std::uint32_t>(i);
    drive.kind = DriveKind::kVerification;
    drive.sample_rate_hz = d.rate_hz;
    drive.drive_m = d.x;
    const int played_before = plant.played;
    const ResponseRecord response = port.Play(drive);
    if (response.rejected) {
      tally.Refused(response.error);
      EXPECT_EQ(plant.played, played_before) << "a refused drive was played";
      continue;
    }
    ASSERT_EQ(plant.played, played_before + 1);
    tally.Accepted(plant.last, config, d, i);
  }
  node.Stop();
  serving.join();
  tally.Report("rig node");
}

}  // namespace
}  // namespace rigloop::services
