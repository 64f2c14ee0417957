// What of the multi-axis campaigns' error can be corrected at all, per band, and how well the
// learned response predicts the next correction's effect (docs/correction.md, "What of the error
// repeats, per band"). On the CVODE road simulators (config/rigs/two_post_halfcar.yaml,
// four_poster.yaml), multi_axis_campaign_test's references and default campaigns: the final drive
// replayed four times with fresh noise streams and the reference recorded twice, so that r - y
// splits per band into the replay's part that does not repeat, the reference's own noise and
// the part that repeats (what a correction can reach); and on the two-post body the learned G per
// bin, and the dampers' law along the trajectory, as predictors of each correction's measured
// change. Slow: every replay is a CVODE integration of the whole rig.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <iostream>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "correction/spectral.hpp"
#include "rig_sim/road_simulator_rig.hpp"
#include "services/campaign/multi_channel_campaign.hpp"
#include "tests/support/road_recording.hpp"
#include "tests/support/road_rigs.hpp"

namespace rigloop::services {
namespace {

using testing::ResponseChannelIndex;

// x filtered by the zero-phase response h(f) on a grid padded to twice its length.
template <typename H>
Eigen::VectorXd Filter(const Eigen::VectorXd& x, double fs, H h) {
  const Eigen::Index m = correction::FastFftLength(2 * x.size());
  Eigen::VectorXcd g(m / 2 + 1);
  for (Eigen::Index k = 0; k <= m / 2; ++k) g[k] = h(fs * static_cast<double>(k) / m);
  return correction::FilterOnGrid(x, g, m);
}

Eigen::VectorXd Band(const Eigen::VectorXd& x, double fs, double lo, double hi) {
  return Filter(x, fs, [=](double f) { return std::complex<double>(f >= lo && f < hi ? 1 : 0); });
}

// Velocity from acceleration, zero below 0.3 Hz.
Eigen::VectorXd Velocity(const Eigen::VectorXd& a, double fs) {
  return Filter(a, fs, [](double f) {
    if (f < 0.3) return std::complex<double>(0.0);
    return 1.0 / std::complex<double>(0.0, 2.0 * std::numbers::pi * f);
  });
}

double Rms(const Eigen::VectorXd& x) { return std::sqrt(x.squaredNorm() / x.size()); }

// One band of one channel, % of the reference's rms: the error (rms over the replays), the
// replay's non-repeating part (pairs of replays: ||y_a - y_b||^2 / 2), the reference's own noise
// (its two recordings, the same way) and what is left, the part that repeats.
struct BandSplit {
  double error = 0.0;
  double replay_noise = 0.0;
  double reference_noise = 0.0;
  double repeating = 0.0;
  double reference = 0.0;  // the reference's own content in the band
};

constexpr int kReplays = 4;

struct Split {
  std::vector<double> noise_floor;            // per channel, %: transducer noise rms / rms(r)
  std::vector<std::vector<BandSplit>> bands;  // per channel, per band of `bands`
  double final_worst_percent = 0.0;
};

Split SplitFinalError(rig_sim::RoadSimulatorRig& rig, const std::vector<std::string>& controlled,
                      std::uint64_t seed, int corrections,
                      const std::vector<std::pair<double, double>>& bands) {
  const double fs = rig.sample_rate_hz();
  testing::RoadRecordingOptions o;
  o.duration_s = 20.0;
  o.first_seed = seed;
  o.peak_displacement_m = 0.025;
  const Eigen::MatrixXd r = testing::RecordRoads(rig, o).Columns(controlled);
  o.noise_stream = 998;  // the same roads recorded again: the reference's noise
  const Eigen::MatrixXd r2 = testing::RecordRoads(rig, o).Columns(controlled);
  MultiChannelCampaignSettings s;
  s.controlled = controlled;
  s.correction.tolerance_percent = 0.0;
  s.correction.max_iterations = corrections;
  const MultiChannelCampaignResult res = RunMultiChannelCampaign(rig, r, fs, s);
  Split out;
  out.final_worst_percent = res.final_worst_percent;
  std::vector<Eigen::MatrixXd> y;
  for (int k = 0; k < kReplays; ++k) {
    const Eigen::MatrixXd m =
        rig.Play(res.final_drive_m, fs, {static_cast<std::uint64_t>(500 + k)}).samples;
    Eigen::MatrixXd yk(r.rows(), r.cols());
    for (std::size_t i = 0; i < controlled.size(); ++i)
      yk.col(static_cast<Eigen::Index>(i)) = m.col(ResponseChannelIndex(rig, controlled[i]));
    y.push_back(yk);
  }
  for (std::size_t ch = 0; ch < controlled.size(); ++ch) {
    const auto i = static_cast<Eigen::Index>(ch);
    const double rr = Rms(r.col(i));
    out.noise_floor.push_back(
        100.0 * rig.response_channels()[ResponseChannelIndex(rig, controlled[ch])].noise_rms / rr);
    std::vector<BandSplit> per_band;
    for (const auto& [lo, hi] : bands) {
      double e2 = 0.0, d2 = 0.0;
      int pairs = 0;
      for (int k = 0; k < kReplays; ++k) {
        e2 += std::pow(Rms(Band(r.col(i) - y[k].col(i), fs, lo, hi)), 2) / kReplays;
        for (int l = k + 1; l < kReplays; ++l, ++pairs)
          d2 += std::pow(Rms(Band(y[k].col(i) - y[l].col(i), fs, lo, hi)), 2) / 2.0;
      }
      d2 /= pairs;
      const double n2 = std::pow(Rms(Band(r.col(i) - r2.col(i), fs, lo, hi)), 2) / 2.0;
      BandSplit b;
      b.error = 100.0 * std::sqrt(e2) / rr;
      b.replay_noise = 100.0 * std::sqrt(d2) / rr;
      b.reference_noise = 100.0 * std::sqrt(n2) / rr;
      b.repeating = 100.0 * std::sqrt(std::max(0.0, e2 - d2 - n2)) / rr;
      b.reference = 100.0 * Rms(Band(r.col(i), fs, lo, hi)) / rr;
      per_band.push_back(b);
    }
    out.bands.push_back(per_band);
  }
  return out;
}

void Print(const std::string& name, const std::vector<std::string>& controlled,
           const std::vector<std::pair<double, double>>& bands, const Split& s) {
  std::cout << "[" << name << "] final worst e_rel " << s.final_worst_percent << " %\n";
  for (std::size_t i = 0; i < controlled.size(); ++i) {
    std::cout << "[" << name << "] " << controlled[i] << ", noise floor " << s.noise_floor[i]
              << " %; per band: error / replay's non-repeating / reference's noise / repeating / "
                 "the reference's content, %\n";
    for (std::size_t b = 0; b < bands.size(); ++b) {
      const BandSplit& x = s.bands[i][b];
      std::cout << "[" << name << "]   " << bands[b].first << "-" << bands[b].second
                << " Hz: " << x.error << " / " << x.replay_noise << " / " << x.reference_noise
                << " / " << x.repeating << " / " << x.reference << "\n";
    }
  }
}

// 0-512 Hz is the whole record at 1024 Hz.
const std::vector<std::pair<double, double>> kBands = {
    {0, 10}, {10, 20}, {20, 50}, {50, 100}, {100, 160}, {160, 513}, {100, 513}, {0, 513}};
constexpr std::size_t kAbove100 = 6;
constexpr std::size_t kWhole = 7;

// The four-poster's band above 100 Hz, which the 0-70 Hz inverse does not correct, holds more
// than the 1 % goal after 8 corrections. Measured, per corner: 1.17 / 1.41 / 1.33 / 1.26 % there,
// of which 1.09 / 1.28 / 1.26 / 1.18 % repeats (0.51-0.57 of it above 160 Hz, where the
// reference's own content is 0.49-0.57 %) and 0.29-0.41 % is the replay's noise (as much again
// the reference's): not noise, the content the drive lacks. The transducers allow far less than
// 1 %: the replay's non-repeating part over the whole record is the noise floor (0.33 / 0.46 /
// 0.33 / 0.35 %), and reference and replay together sqrt(2) x that, 0.46-0.65 %.
TEST(MultiAxisErrorSplit, FourPosterAbove100HzRepeats) {
  rig_sim::RoadSimulatorRig rig(testing::FourPosterConfig());
  const std::vector<std::string> body = {
      "body.front_left.acceleration", "body.front_right.acceleration",
      "body.rear_left.acceleration", "body.rear_right.acceleration"};
  const Split s = SplitFinalError(rig, body, 53, 8, kBands);
  Print("four-poster 53", body, kBands, s);
  for (std::size_t i = 0; i < body.size(); ++i) {
    SCOPED_TRACE(body[i]);
    const BandSplit& whole = s.bands[i][kWhole];
    const BandSplit& high = s.bands[i][kAbove100];
    EXPECT_NEAR(whole.replay_noise / s.noise_floor[i], 1.0, 0.1);     // measured 1.00
    EXPECT_NEAR(whole.reference_noise / s.noise_floor[i], 1.0, 0.1);  // measured 1.00-1.01
    EXPECT_LT(std::sqrt(2.0) * s.noise_floor[i], 0.7);                // measured 0.46-0.65
    EXPECT_GT(high.repeating, 0.9);                                   // measured 1.09-1.28
    EXPECT_GT(high.repeating, 2.5 * high.replay_noise);               // measured 3.1-4.3x
  }
}

// On the two-post body the band above 100 Hz is mostly noise (the rig makes the reference's
// content there from the lower band's drive) and 10-50 Hz repeats. Measured front / rear: above
// 100 Hz 0.61 / 0.47 %, repeating 0.18 / 0.17, the replay's noise 0.41 / 0.31; 10-20 Hz 0.97 /
// 0.94 %, repeating 0.97 / 0.94, the noise 0.07 / 0.05; 20-50 Hz 1.02 / 1.03, noise 0.11 / 0.09.
TEST(MultiAxisErrorSplit, TwoPostBodyWheelHopErrorRepeatsAndAbove100HzIsNoise) {
  rig_sim::RoadSimulatorRig rig(testing::TwoPostConfig());
  const std::vector<std::string> body = {"body.front.acceleration", "body.rear.acceleration"};
  const Split s = SplitFinalError(rig, body, 43, 5, kBands);
  Print("two-post 43", body, kBands, s);
  for (std::size_t i = 0; i < body.size(); ++i) {
    SCOPED_TRACE(body[i]);
    const BandSplit& high = s.bands[i][kAbove100];
    EXPECT_LT(high.repeating, 0.75 * high.replay_noise);  // measured 0.44-0.57
    for (std::size_t b : {1u, 2u}) {
      EXPECT_GT(s.bands[i][b].repeating, 5.0 * s.bands[i][b].replay_noise) << b;  // 9-18x
    }
  }
}

struct StateRecorder : MultiChannelCampaignObserver {
  std::vector<correction::MultiChannelSessionState> states;
  void OnSessionState(const correction::MultiChannelSessionState& s) override {
    states.push_back(s);
  }
};

// Per bin k in [lo, hi) the least squares B_k (q x p) of Y ~ B X pooled over the pairs j (weight
// w_j) and the bins k - h .. k + h; regs[j] bins x p, outs[j] bins x q.
std::vector<Eigen::MatrixXcd> Pooled(const std::vector<Eigen::MatrixXcd>& regs,
                                     const std::vector<Eigen::MatrixXcd>& outs,
                                     const std::vector<double>& w, int h, Eigen::Index lo,
                                     Eigen::Index hi) {
  const Eigen::Index bins = regs[0].rows(), p = regs[0].cols(), q = outs[0].cols();
  std::vector<Eigen::MatrixXcd> out(bins, Eigen::MatrixXcd::Zero(q, p));
  for (Eigen::Index k = lo; k < hi; ++k) {
    Eigen::MatrixXcd xx = Eigen::MatrixXcd::Zero(p, p), yx = Eigen::MatrixXcd::Zero(q, p);
    for (std::size_t j = 0; j < regs.size(); ++j)
      for (Eigen::Index b = std::max<Eigen::Index>(0, k - h); b <= std::min(bins - 1, k + h); ++b) {
        const Eigen::VectorXcd x = regs[j].row(b).transpose();
        const Eigen::VectorXcd y = outs[j].row(b).transpose();
        xx += w[j] * x * x.adjoint();
        yx += w[j] * y * x.adjoint();
      }
    xx += 1e-12 * xx.trace().real() / p * Eigen::MatrixXcd::Identity(p, p);
    out[k] = yx * xx.inverse();
  }
  return out;
}

// How well the next correction's effect is predicted on the two-post body (seed 43, the default
// campaign, 5 corrections; docs/correction.md, "What of the error repeats, per band"): each pair
// (u_t - u_{t-1}, y(u_t) - y(u_{t-1})) predicted from the pairs before it (forgetting 0.3, +-4
// bins, no prior: the learned G as the session pools it) by
//   G per bin:  dY = G dU;
//   G and the dampers' slopes along the trajectory: dY = G dU + sum_p H_p X_p, X_p = w_p(v) dv
//   per axle, w_p the four pieces of the digressive asymmetric law (rebound / compression x below
//   / above the 0.12 m/s knee), v the suspension velocity (wheel minus body acceleration over
//   the axle, integrated) before the step, dv its change: measured (the bound: dv is a response
//   of the step itself) or predicted per bin from dU (the wheel accelerations learned as the body
//   ones are); H_p per bin over +-12 bins.
// Measured, the misprediction ||dY - dY_hat|| / ||dY|| at 10-20 Hz for iterations 1 -> 2 to 4 -> 5:
// G 0.57-0.81; with the slopes and the measured dv 0.31-0.43; with dv predicted 0.55-0.74. So
// the dampers' law explains half of what a G per bin misses, but only where the suspension's
// velocity change is known (a bound that flatters the slopes: the measured dv holds the body
// velocity's change, the integral of the very dY predicted; the same bound fitted with FIRs in
// time, scripts/multi-step-predict, leaves 0.59): predicted per bin it is missed as much (the damper is inside the
// loop that sets it), and a learned response that sees the wheel channels gains 0.02-0.07.
TEST(MultiAxisErrorSplit, NextStepPredictedByGPerBinAndByTheDampersSlopes) {
  rig_sim::RoadSimulatorRig rig(testing::TwoPostConfig());
  const double fs = rig.sample_rate_hz();
  const std::vector<std::string> kBody = {"body.front.acceleration", "body.rear.acceleration"};
  testing::RoadRecordingOptions o;
  o.duration_s = 20.0;
  o.first_seed = 43;
  o.peak_displacement_m = 0.025;
  const Eigen::MatrixXd ref = testing::RecordRoads(rig, o).Columns(kBody);
  const Eigen::Index n = ref.rows();
  MultiChannelCampaignSettings settings;
  settings.controlled = kBody;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.max_iterations = 5;
  StateRecorder recorder;
  const MultiChannelCampaignResult res = RunMultiChannelCampaign(rig, ref, fs, settings, &recorder);
  for (const auto& it : res.iterations) ASSERT_FALSE(it.rolled_back) << it.index;
  // The drives played, u_0 first, as the session offered them.
  std::vector<Eigen::MatrixXd> u;
  for (const auto& st : recorder.states) {
    if (st.pending.index == static_cast<int>(u.size())) u.push_back(st.pending.drive_m);
  }
  ASSERT_EQ(u.size(), 6u);
  const Eigen::Index bf = ResponseChannelIndex(rig, kBody[0]);
  const Eigen::Index br = ResponseChannelIndex(rig, kBody[1]);
  const Eigen::Index wf = ResponseChannelIndex(rig, "wheel.front.acceleration");
  const Eigen::Index wr = ResponseChannelIndex(rig, "wheel.rear.acceleration");
  const correction::FrequencyGrid grid =
      correction::FrequencyGrid::ForRecord(n, std::max<Eigen::Index>(n / 4, 4096));
  const Eigen::VectorXd f = grid.FrequenciesHz(fs);
  const Eigen::Index m = grid.fft_length;
  // y[0] at rest, y[k] (and the suspension velocities vs[k]) the response to u[k - 1].
  std::vector<Eigen::MatrixXd> y, vs;
  const Eigen::MatrixXd rest = Eigen::MatrixXd::Zero(n, 2);
  for (std::size_t k = 0; k <= u.size(); ++k) {
    const Eigen::MatrixXd played = rig.Play(k == 0 ? rest : u[k - 1], fs, {7}).samples;
    Eigen::MatrixXd yk(n, 2), vk(n, 2);
    yk << played.col(bf), played.col(br);
    vk.col(0) = Velocity(played.col(wf) - played.col(bf), fs);
    vk.col(1) = Velocity(played.col(wr) - played.col(br), fs);
    y.push_back(yk);
    vs.push_back(vk);
  }
  const auto fft = [&](const Eigen::MatrixXd& x) {
    Eigen::MatrixXcd spectrum(grid.bins(), x.cols());
    for (Eigen::Index c = 0; c < x.cols(); ++c) spectrum.col(c) = correction::RealFft(x.col(c), m);
    return spectrum;
  };
  const auto pieces = [&](const Eigen::MatrixXd& v, const Eigen::MatrixXd& dv) {
    Eigen::MatrixXd x(n, 8);
    for (int a = 0; a < 2; ++a) {
      for (Eigen::Index t = 0; t < n; ++t) {
        const double rebound = 0.5 * (1 + std::tanh(v(t, a) / 1e-3));  // the law's blend
        const double above = 0.5 * (1 + std::tanh((std::abs(v(t, a)) - 0.12) / 0.01));
        x(t, 4 * a + 0) = rebound * (1 - above) * dv(t, a);
        x(t, 4 * a + 1) = rebound * above * dv(t, a);
        x(t, 4 * a + 2) = (1 - rebound) * (1 - above) * dv(t, a);
        x(t, 4 * a + 3) = (1 - rebound) * above * dv(t, a);
      }
    }
    return x;
  };
  std::vector<Eigen::MatrixXcd> du, dy, dv, slopes;
  for (std::size_t j = 0; j < u.size(); ++j) {
    du.push_back(fft(u[j] - (j == 0 ? rest : u[j - 1])));
    dy.push_back(fft(y[j + 1] - y[j]));
    dv.push_back(fft(vs[j + 1] - vs[j]));
    Eigen::MatrixXcd aug(grid.bins(), 10);
    aug << du.back(), fft(pieces(vs[j], vs[j + 1] - vs[j]));
    slopes.push_back(aug);
  }
  const int h = settings.correction.learning.smoothing_bins;
  Eigen::Index lo = 0, hi = 0;
  while (lo < grid.bins() && f[lo] < 2.0) ++lo;
  while (hi < grid.bins() && f[hi] < 100.0) ++hi;
  const auto band_norm = [&](const Eigen::MatrixXcd& e, Eigen::Index c) {
    double s2 = 0.0;
    for (Eigen::Index k = 0; k < grid.bins(); ++k) {
      if (f[k] >= 10.0 && f[k] < 20.0) s2 += std::norm(e(k, c));
    }
    return std::sqrt(s2);
  };
  // From the second correction on (the first is predicted from the origin pair alone).
  for (std::size_t t = 2; t < u.size(); ++t) {
    std::vector<double> w;
    std::vector<Eigen::MatrixXcd> g_regs, s_regs, outs, v_outs;
    for (std::size_t j = 0; j < t; ++j) {
      w.push_back(
          std::pow(settings.correction.learning.forgetting, static_cast<double>(t - 1 - j)));
      g_regs.push_back(du[j]);
      s_regs.push_back(slopes[j]);
      outs.push_back(dy[j]);
      v_outs.push_back(dv[j]);
    }
    const auto g = Pooled(g_regs, outs, w, h, lo, hi);
    const auto gs = Pooled(s_regs, outs, w, 3 * h, lo, hi);
    const auto gv = Pooled(g_regs, v_outs, w, h, lo, hi);
    Eigen::MatrixXcd dv_hat = Eigen::MatrixXcd::Zero(grid.bins(), 2);
    for (Eigen::Index k = lo; k < hi; ++k) {
      dv_hat.row(k) = (gv[k] * du[t].row(k).transpose()).transpose();
    }
    Eigen::MatrixXd dv_hat_t(n, 2);
    for (int a = 0; a < 2; ++a) dv_hat_t.col(a) = correction::InverseRealFft(dv_hat.col(a), m, n);
    const Eigen::MatrixXcd predicted_slopes = fft(pieces(vs[t], dv_hat_t));
    Eigen::MatrixXcd e_g = dy[t], e_measured = dy[t], e_predicted = dy[t];
    for (Eigen::Index k = lo; k < hi; ++k) {
      Eigen::VectorXcd measured(10), predicted(10);
      measured << du[t].row(k).transpose(), slopes[t].row(k).segment(2, 8).transpose();
      predicted << du[t].row(k).transpose(), predicted_slopes.row(k).transpose();
      e_g.row(k) -= (g[k] * du[t].row(k).transpose()).transpose();
      e_measured.row(k) -= (gs[k] * measured).transpose();
      e_predicted.row(k) -= (gs[k] * predicted).transpose();
    }
    for (Eigen::Index c = 0; c < 2; ++c) {
      const double d = band_norm(dy[t], c);
      const double by_g = band_norm(e_g, c) / d;
      const double by_measured = band_norm(e_measured, c) / d;
      const double by_predicted = band_norm(e_predicted, c) / d;
      std::cout << "[prediction] iteration " << t - 1 << " -> " << t << ", "
                << kBody[static_cast<std::size_t>(c)] << ", 10-20 Hz misprediction: G " << by_g
                << ", G + slopes (dv measured) " << by_measured << ", (dv predicted) "
                << by_predicted << "\n";
      SCOPED_TRACE("iteration " + std::to_string(t) + ", " + kBody[static_cast<std::size_t>(c)]);
      EXPECT_GT(by_g, 0.5);                  // measured 0.57-0.81
      EXPECT_LT(by_measured, 0.8 * by_g);    // measured 0.42-0.73x
      EXPECT_GT(by_predicted, 0.85 * by_g);  // measured 0.91-1.01x
    }
  }
}

}  // namespace
}  // namespace rigloop::services
