// What a correction step's part above 20 Hz does to the 5-20 Hz body accelerations of the CVODE
// two-post rig (config/rigs/two_post_halfcar.yaml), the effect no G per bin holds
// (docs/correction.md, "The cross-frequency step, measured"): on the remote-acceleration
// campaign of multi_axis_campaign_test (reference seed 43, the defaults), the step from iteration
// 3 to 4 split at 20 Hz, its upper part played alone on iteration 3's drive. It is linear in the
// step (half the step, half the change) and explained by the dampers' slope switching with the
// sign of the suspension velocity along the trajectory (the asymmetric rebound / compression law
// times the step's own velocity change), not by a rectification (|v|) or a square; and a
// campaign whose every correction is compensated for it (an oracle: two extra plays per
// correction, which a rig would not make) gains little: the bound of building a predictor of it.
// Slow: every replay is a CVODE integration of the whole rig.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <complex>
#include <functional>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include "correction/drive_safety.hpp"
#include "correction/spectral.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/road_rigs.hpp"

namespace rigloop::services {
namespace {

using testing::ResponseChannelIndex;

const std::vector<std::string> kBody = {"body.front.acceleration", "body.rear.acceleration"};
constexpr double kSplitHz = 20.0;

// multi_axis_campaign_test's reference: 20 s, 25 mm / 0.3 m/s roads from seed 43, at rest 1.5 s
// at each end, noise stream 999.
Eigen::MatrixXd Reference(rig_sim::RoadSimulatorRig& rig) {
  testing::RoadRecordingOptions o;
  o.duration_s = 20.0;
  o.first_seed = 43;
  o.peak_displacement_m = 0.025;
  return testing::RecordRoads(rig, o).Columns(kBody);
}

// x filtered by the zero-phase response h(f) on a grid padded to twice its length.
Eigen::VectorXd Filter(const Eigen::VectorXd& x, double fs,
                       const std::function<std::complex<double>(double)>& h) {
  const Eigen::Index m = correction::FastFftLength(2 * x.size());
  Eigen::VectorXcd on_grid(m / 2 + 1);
  for (Eigen::Index k = 0; k <= m / 2; ++k) on_grid[k] = h(fs * static_cast<double>(k) / m);
  return correction::FilterOnGrid(x, on_grid, m);
}

Eigen::VectorXd Band(const Eigen::VectorXd& x, double fs, double low_hz, double high_hz) {
  return Filter(x, fs, [=](double f) { return (f >= low_hz && f < high_hz) ? 1.0 : 0.0; });
}

// Velocity from acceleration, zero below 0.3 Hz.
Eigen::VectorXd Integrate(const Eigen::VectorXd& a, double fs) {
  return Filter(a, fs, [](double f) {
    if (f < 0.3) return std::complex<double>(0.0);
    return 1.0 / std::complex<double>(0.0, 2.0 * std::numbers::pi * f);
  });
}

double Rms(const Eigen::VectorXd& x) { return std::sqrt(x.squaredNorm() / x.size()); }

// Each column of f delayed by -taps..taps samples (zero outside the record).
Eigen::MatrixXd Taps(const Eigen::MatrixXd& f, int taps) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(f.rows(), f.cols() * (2 * taps + 1));
  Eigen::Index column = 0;
  for (Eigen::Index j = 0; j < f.cols(); ++j) {
    for (int m = -taps; m <= taps; ++m, ++column) {
      for (Eigen::Index t = std::max<Eigen::Index>(0, m); t < f.rows() + std::min(0, m); ++t)
        out(t, column) = f(t - m, j);
    }
  }
  return out;
}

// Per body channel, the 10-20 Hz rms of what the least-squares fit of the 5-50 Hz target on the
// regressors leaves, over the target's own 10-20 Hz rms.
std::vector<double> Unexplained(const Eigen::MatrixXd& target, const Eigen::MatrixXd& regressors,
                                double fs) {
  const Eigen::MatrixXd residual =
      target - regressors * regressors.colPivHouseholderQr().solve(target);
  std::vector<double> out;
  for (Eigen::Index i = 0; i < target.cols(); ++i) {
    out.push_back(Rms(Band(residual.col(i), fs, 10, 20)) / Rms(Band(target.col(i), fs, 10, 20)));
  }
  return out;
}

struct DriveRecorder : MultiChannelCampaignObserver {
  std::vector<Eigen::MatrixXd> drives;
  void OnIteration(const correction::MultiChannelRecord& /*record*/, const Eigen::MatrixXd& drive,
                   const Eigen::MatrixXd& /*response*/) override {
    drives.push_back(drive);
  }
};

TEST(MultiAxisCrossFrequency, StepAbove20HzMovesTheWheelHopBandThroughTheDampersSlope) {
  rig_sim::RoadSimulatorRig rig(testing::TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::MatrixXd reference = Reference(rig);
  MultiChannelCampaignSettings settings;
  settings.controlled = kBody;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.max_iterations = 4;
  DriveRecorder recorder;
  const MultiChannelCampaignResult r =
      RunMultiChannelCampaign(rig, reference, fs, settings, &recorder);
  ASSERT_EQ(recorder.drives.size(), 5u);
  ASSERT_FALSE(r.iterations[4].rolled_back);  // the step 3 -> 4 is from iteration 3
  const Eigen::MatrixXd& u3 = recorder.drives[3];
  const Eigen::MatrixXd step = recorder.drives[4] - u3;
  Eigen::MatrixXd high(step.rows(), step.cols());
  for (Eigen::Index c = 0; c < step.cols(); ++c) high.col(c) = Band(step.col(c), fs, kSplitHz, fs);

  // The channels without transducer noise and filter: the changes are the rig's alone.
  const auto play = [&](const Eigen::MatrixXd& u) { return rig.PlayTrace(u, fs, {7}).true_channels; };
  const Eigen::MatrixXd y3 = play(u3);
  const std::vector<Eigen::Index> body = {ResponseChannelIndex(rig, kBody[0]),
                                          ResponseChannelIndex(rig, kBody[1])};
  const std::vector<Eigen::Index> wheel = {ResponseChannelIndex(rig, "wheel.front.acceleration"),
                                           ResponseChannelIndex(rig, "wheel.rear.acceleration")};
  // The 10-20 Hz change of each body channel, % of the reference's rms.
  const auto change = [&](const Eigen::MatrixXd& y) {
    std::vector<double> out;
    for (std::size_t i = 0; i < 2; ++i) {
      out.push_back(100.0 * Rms(Band(y.col(body[i]) - y3.col(body[i]), fs, 10, 20)) /
                    Rms(reference.col(static_cast<Eigen::Index>(i))));
    }
    return out;
  };
  const Eigen::MatrixXd y_high = play(u3 + high);
  const std::vector<double> full = change(y_high);
  const std::vector<double> half = change(play(u3 + 0.5 * high));
  const std::vector<double> negative = change(play(u3 - high));
  std::cout << "[cross] step above " << kSplitHz << " Hz: 10-20 Hz change front / rear " << full[0]
            << " / " << full[1] << " %, half the step " << half[0] << " / " << half[1]
            << " %, its negative " << negative[0] << " / " << negative[1] << " %\n";

  // The regressors, each band-passed to the 5-50 Hz target's band, +-3 taps.
  Eigen::MatrixXd target(step.rows(), 2);
  Eigen::MatrixXd slope(step.rows(), 4);
  Eigen::MatrixXd rectified(step.rows(), 2);
  Eigen::MatrixXd square(step.rows(), 2);
  for (Eigen::Index k = 0; k < 2; ++k) {
    const auto i = static_cast<std::size_t>(k);
    target.col(k) = Band(y_high.col(body[i]) - y3.col(body[i]), fs, 5, 50);
    // Suspension velocity (wheel minus body over the axle) along the trajectory and its change.
    const Eigen::VectorXd v3 = Integrate(y3.col(wheel[i]) - y3.col(body[i]), fs);
    const Eigen::VectorXd v = Integrate(y_high.col(wheel[i]) - y_high.col(body[i]), fs);
    const Eigen::VectorXd dv = v - v3;
    // The damper's slope switches between rebound and compression with the sign of v (its
    // blend velocity is 1 mm/s): sign(v3) dv and dv.
    const Eigen::VectorXd sign = v3.unaryExpr([](double x) { return std::tanh(x / 1e-3); });
    slope.col(2 * k) = Band(sign.cwiseProduct(dv), fs, 5, 50);
    slope.col(2 * k + 1) = Band(dv, fs, 5, 50);
    rectified.col(k) = Band(v.cwiseAbs() - v3.cwiseAbs(), fs, 5, 50);
    const Eigen::VectorXd velocity = Filter(high.col(k), fs, [](double f) {
      return std::complex<double>(0.0, 2.0 * std::numbers::pi * f);
    });
    square.col(k) = Band(velocity.cwiseAbs2(), fs, 5, 50);
  }
  const std::vector<double> by_slope = Unexplained(target, Taps(slope, 3), fs);
  const std::vector<double> by_rectified = Unexplained(target, Taps(rectified, 3), fs);
  const std::vector<double> by_square = Unexplained(target, Taps(square, 3), fs);
  std::cout << "[cross] 10-20 Hz left unexplained, front / rear: damper slope " << by_slope[0]
            << " / " << by_slope[1] << ", |v| change " << by_rectified[0] << " / "
            << by_rectified[1] << ", drive velocity squared " << by_square[0] << " / "
            << by_square[1] << "\n";
  for (std::size_t i = 0; i < 2; ++i) {
    SCOPED_TRACE(kBody[i]);
    EXPECT_GT(full[i], 0.5);  // measured 0.82-0.85 %
    // Linear in the step: half of it moves the band by half, its negative by as much.
    EXPECT_NEAR(half[i] / full[i], 0.5, 0.05);      // measured 0.52
    EXPECT_NEAR(negative[i] / full[i], 1.0, 0.15);  // measured 1.05-1.08
    EXPECT_LT(by_slope[i], 0.35);                   // measured 0.20-0.23
    EXPECT_GT(by_rectified[i], 0.9);                // measured 0.98-1.01
    EXPECT_GT(by_square[i], 0.9);                   // measured 1.00
  }
}

// Stops the campaign after each replay: the test changes the pending drive and resumes.
struct OneReplayAtATime : MultiChannelCampaignObserver {
  Eigen::MatrixXd identification_drive;
  Eigen::MatrixXd identification_response;
  correction::MultiChannelSessionState state;
  std::vector<correction::MultiChannelRecord> records;
  int replays = 0;
  void OnIdentification(const Eigen::MatrixXd& drive, const Eigen::MatrixXd& response) override {
    identification_drive = drive;
    identification_response = response;
  }
  void OnIteration(const correction::MultiChannelRecord& record, const Eigen::MatrixXd& /*drive*/,
                   const Eigen::MatrixXd& /*response*/) override {
    records.push_back(record);
    ++replays;
  }
  void OnSessionState(const correction::MultiChannelSessionState& s) override { state = s; }
  bool StopRequested() override { return replays >= 1; }
};

// The upper bound of compensating the step's cross-frequency effect: every correction's step
// u - u_b split at 20 Hz, the upper part played alone on u_b (two oracle plays, same noise
// stream), its 5-17 Hz effect rho (a raised cosine to 20 Hz) cancelled by the drive change
// G^-1 rho from the campaign's own pooled pairs (no prior; the learned sums of the state), the
// drive passed through MakeSafeDrive per channel as the session does, and the campaign resumed
// with it.
TEST(MultiAxisCrossFrequency, CompensatingItExactlyGainsLittle) {
  rig_sim::RoadSimulatorRig rig(testing::TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const Eigen::MatrixXd reference = Reference(rig);
  const Eigen::Index n = reference.rows();
  MultiChannelCampaignSettings settings;
  settings.controlled = kBody;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.max_iterations = 5;
  const MultiChannelCampaignResult plain = RunMultiChannelCampaign(rig, reference, fs, settings);

  OneReplayAtATime stepper;
  RunMultiChannelCampaign(rig, reference, fs, settings, &stepper);
  const std::vector<Eigen::Index> body = {ResponseChannelIndex(rig, kBody[0]),
                                          ResponseChannelIndex(rig, kBody[1])};
  const correction::FrequencyGrid grid =
      correction::FrequencyGrid::ForRecord(n, std::max<Eigen::Index>(n / 4, 4096));
  const Eigen::VectorXd f = grid.FrequenciesHz(fs);
  const Eigen::VectorXd compensated = correction::CosineBandMask(f, 5.0, 17.0, 3.0);
  const Eigen::Index taper = correction::TaperSamples(settings.correction.safety.taper_s, fs);
  const int h = settings.correction.learning.smoothing_bins;
  while (stepper.state.status == correction::SessionStatus::kRunning) {
    correction::MultiChannelSessionState state = stepper.state;
    ASSERT_EQ(state.learned.uu.rows(), grid.bins());
    const Eigen::MatrixXd& ub = state.best_drive_m;
    Eigen::MatrixXd high(n, 2);
    for (Eigen::Index c = 0; c < 2; ++c)
      high.col(c) = Band(state.pending.drive_m.col(c) - ub.col(c), fs, kSplitHz, fs);
    const Eigen::MatrixXd y_b = rig.Play(ub, fs, {7}).samples;
    const Eigen::MatrixXd y_high = rig.Play(ub + high, fs, {7}).samples;
    Eigen::MatrixXcd rho(grid.bins(), 2);
    for (Eigen::Index i = 0; i < 2; ++i) {
      const auto col = body[static_cast<std::size_t>(i)];
      rho.col(i) = correction::RealFft(y_high.col(col) - y_b.col(col), grid.fft_length);
    }
    Eigen::MatrixXcd du = Eigen::MatrixXcd::Zero(grid.bins(), 2);
    for (Eigen::Index k = 0; k < grid.bins(); ++k) {
      if (!(compensated[k] > 0)) continue;
      Eigen::Matrix2cd p = Eigen::Matrix2cd::Zero();
      Eigen::Matrix2cd c = Eigen::Matrix2cd::Zero();
      for (Eigen::Index j = std::max<Eigen::Index>(0, k - h);
           j <= std::min<Eigen::Index>(grid.bins() - 1, k + h); ++j) {
        p += state.learned.uu.row(j).transpose().reshaped(2, 2);
        c += state.learned.yu.row(j).transpose().reshaped(2, 2);
      }
      const Eigen::Matrix2cd g = c * p.inverse();
      du.row(k) = (compensated[k] * g.inverse() * rho.row(k).transpose()).transpose();
    }
    for (Eigen::Index c = 0; c < 2; ++c) {
      Eigen::VectorXd drive = state.pending.drive_m.col(c) -
                              correction::InverseRealFft(du.col(c), grid.fft_length, n);
      correction::ApplyCosineTaper(drive, taper);
      const correction::SafeDrive safe =
          correction::MakeSafeDrive(drive, fs, state.drives[static_cast<std::size_t>(c)].limits,
                                    state.options.safety);
      ASSERT_FALSE(safe.refused) << safe.message;
      state.pending.drive_m.col(c) = safe.drive_m;
    }
    stepper.replays = 0;
    ResumeMultiChannelCampaign(
        rig,
        {stepper.identification_drive, stepper.identification_response, state, nullptr, {}, {}, {}},
        settings, &stepper);
  }
  ASSERT_EQ(stepper.records.size(), plain.iterations.size());
  std::cout << "[cross] worst e_rel per iteration, campaign / compensated by the oracle:";
  for (std::size_t i = 0; i < plain.iterations.size(); ++i) {
    std::cout << " " << plain.iterations[i].worst_percent << " / "
              << stepper.records[i].worst_percent;
  }
  std::cout << "\n";
  const double oracle = stepper.state.best_error_percent;
  // Measured 1.80 -> 1.47 % (iterations 2-5: 8.13 / 7.75, 4.46 / 3.94, 2.64 / 2.20, 1.80 / 1.47):
  // a perfect prediction of the effect gains a fifth, and 1 % is not within reach of it
  // (docs/correction.md).
  EXPECT_LT(oracle, 0.9 * plain.final_worst_percent);  // measured 0.82
  EXPECT_GT(oracle, 1.2);
}

}  // namespace
}  // namespace rigloop::services
