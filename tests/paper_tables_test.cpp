// The seed paper's Tables 2 and 3 (bypass throttle open and closed, six structures, best fit %)
// on the simulated MSP25, plain and with a lab's disturbances (docs/paper_reproduction.md,
// "Tables 2 and 3"). Each rig gets a campaign's identification run, exactly as `rigloop campaign`
// plays it (config/campaigns/default.yaml's excitation, noise stream noise_seed * 1000), split in
// halves as issue 19 measured it (first half estimates, second half validates, each segment
// mean-removed), and the six structures are fitted through core::SelectModel, the path of
// `rigloop identify`. The test prints the table (stdout) and checks what the reproduction
// claims: every structure fits; on the lab rigs the Box-Jenkins noise model H = C/D of
// BJ(3,3,4,4,1) has no spectral peak within 2 Hz of the pump's pumping frequency. The two tests
// after it follow the ripple from the supply port to that noise model and say why
// (docs/paper_reproduction.md, "BJ's noise model and the pump").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "core/fit_metrics.hpp"
#include "core/io_data.hpp"
#include "core/model_selection.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_filter.hpp"
#include "correction/psd.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "services/campaign/campaign.hpp"
#include "services/config/campaign_config.hpp"
#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

constexpr double kPi = std::numbers::pi;

struct RigCase {
  const char* file;  // config/rigs/<file>.yaml
  bool bypass_open;
  bool lab;
};
constexpr RigCase kRigs[] = {{"msp25_bypass_open", true, false},
                             {"msp25_lab_bypass_open", true, true},
                             {"msp25_bypass_closed", false, false},
                             {"msp25_lab", false, true}};

// The paper's six structures; its PEM(4) is MATLAB's pem of order 4, a state-space innovations
// model, which is ssest:4 here.
const std::vector<std::string> kSpecs = {"arx:4,3,1",    "arx:10,6,1", "oe:3,4,1",
                                         "bj:3,3,4,4,1", "ssest:4",    "armax:4,4,4,1"};
constexpr double kPaperOpen[] = {67, 77, 87, 89, 86, 81};    // Table 2
constexpr double kPaperClosed[] = {62, 78, 85, 91, 85, 80};  // Table 3

struct Peak {
  double frequency_hz = 0.0;
  double prominence_db = 0.0;  // |H| at the peak over the lower of its two flanking minima
};

// The local maxima of |H(e^jω)| on a 0.05 Hz grid from 1 Hz to just below Nyquist.
std::vector<Peak> NoiseModelPeaks(const core::PolynomialModel& model, double fs) {
  std::vector<double> f;
  for (double hz = 1.0; hz < 0.5 * fs - 1.0; hz += 0.05) f.push_back(hz);
  Eigen::VectorXd omega(static_cast<Eigen::Index>(f.size()));
  for (std::size_t i = 0; i < f.size(); ++i)
    omega[static_cast<Eigen::Index>(i)] = 2.0 * kPi * f[i] / fs;
  const Eigen::VectorXd mag = model.FrequencyResponseH(omega).cwiseAbs();
  std::vector<Peak> peaks;
  for (Eigen::Index i = 1; i + 1 < mag.size(); ++i) {
    if (!(mag[i] > mag[i - 1] && mag[i] >= mag[i + 1])) continue;
    double left = mag[i], right = mag[i];
    for (Eigen::Index j = i - 1; j >= 0 && mag[j] <= left; --j) left = mag[j];
    for (Eigen::Index j = i + 1; j < mag.size() && mag[j] <= right; ++j) right = mag[j];
    peaks.push_back(
        {f[static_cast<std::size_t>(i)], 20.0 * std::log10(mag[i] / std::max(left, right))});
  }
  return peaks;
}

// The complex amplitude of the component at f_hz in x[from, from + n) sampled at fs (single-bin
// DFT, mean removed; phase referred to sample 0).
std::complex<double> Line(const Eigen::VectorXd& x, Eigen::Index from, Eigen::Index n, double f_hz,
                          double fs) {
  std::complex<double> acc = 0.0;
  const double mean = x.segment(from, n).mean();
  for (Eigen::Index k = from; k < from + n; ++k) {
    acc += (x[k] - mean) * std::polar(1.0, -2.0 * kPi * f_hz * static_cast<double>(k) / fs);
  }
  return 2.0 * acc / static_cast<double>(n);
}

// The rms of x's content between f_lo and f_hi (Hz), from its DFT bins (Parseval).
double BandRms(const Eigen::VectorXd& x, double fs, double f_lo, double f_hi) {
  const Eigen::Index n = x.size();
  double power = 0.0;
  const auto k_lo = static_cast<Eigen::Index>(std::ceil(f_lo * static_cast<double>(n) / fs));
  const auto k_hi = static_cast<Eigen::Index>(std::floor(f_hi * static_cast<double>(n) / fs));
  for (Eigen::Index k = std::max<Eigen::Index>(k_lo, 1); k <= k_hi && 2 * k < n; ++k) {
    const std::complex<double> step =
        std::polar(1.0, -2.0 * kPi * static_cast<double>(k) / static_cast<double>(n));
    std::complex<double> w = 1.0, acc = 0.0;
    for (Eigen::Index i = 0; i < n; ++i, w *= step) acc += x[i] * w;
    power += 2.0 * std::norm(acc) / (static_cast<double>(n) * static_cast<double>(n));
  }
  return std::sqrt(power);
}

struct RigResult {
  Eigen::VectorXd u, y;     // the identification run
  double output_rms = 0.0;  // of the validation half, mean removed
  std::vector<double> simulation, prediction1, r2_prediction1;
  std::vector<std::string> status;
  std::vector<Peak> bj_peaks;
  double pumping_hz = 0.0;
};

rig_sim::Msp25Config LoadRig(const char* file) {
  return services::LoadRigConfig(testing::SourcePath(std::string("config/rigs/") + file + ".yaml"));
}

RigResult Reproduce(const rig_sim::Msp25Config& config,
                    const std::vector<std::string>& specs = kSpecs) {
  rig_sim::Msp25Rig rig(config);
  const services::CampaignSettings settings =
      services::LoadCampaignSettings(testing::SourcePath("config/campaigns/default.yaml"));
  const double fs = rig.sample_rate_hz();
  const Eigen::VectorXd u = services::IdentificationDrive(settings, fs, rig.limits());
  // The campaign's first replay (the identification run) has noise stream noise_seed * 1000.
  const Eigen::VectorXd y = rig.Play(u, fs, {settings.noise_seed * 1000}).displacement_m;
  const core::IoData data = core::IoData::Siso(u, y, 1.0 / fs);
  const Eigen::Index half = data.samples() / 2;
  const core::IoData estimation = data.Range(0, half).Detrended(core::Detrend::kMean);
  const core::IoData validation = data.Range(half, data.samples()).Detrended(core::Detrend::kMean);

  RigResult result;
  result.u = u;
  result.y = y;
  result.output_rms =
      std::sqrt(validation.output(0).squaredNorm() / static_cast<double>(validation.samples()));
  result.pumping_hz = rig_sim::PumpingFrequencyHz(config);
  const core::ModelSelection selection = core::SelectModel(specs, estimation, validation);
  for (const core::CandidateFit& fit : selection.candidates) {
    result.simulation.push_back(fit.validation.simulation);
    result.prediction1.push_back(fit.validation.prediction1);
    double r2 = std::nan("");
    if (fit.model != nullptr) {
      const Eigen::MatrixXd p1 =
          fit.model->PredictOutputs(validation, core::InitialState::kEstimate);
      r2 = 100.0 * core::PaperRSquared(validation.output(0), p1.col(0));
    }
    result.r2_prediction1.push_back(r2);
    result.status.push_back(fit.StatusText());
  }
  // The same BJ fit as the family's (default PEM options), for its noise model C/D.
  const core::PolynomialEstimate bj =
      core::EstimatePem(estimation, core::PolynomialOrders::Bj(3, 3, 4, 4, 1), {});
  result.bj_peaks = NoiseModelPeaks(bj.model, fs);
  return result;
}

TEST(PaperTables, SixStructuresOnThePlainAndTheLabRigWithTheThrottleOpenAndClosed) {
  std::vector<RigResult> results;
  std::printf(
      "\n| structure | rig | paper %% | fit sim %% | fit 1-step %% | R² 1-step %% | status |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const RigCase& rig_case : kRigs) {
    results.push_back(Reproduce(LoadRig(rig_case.file)));
    const RigResult& r = results.back();
    for (std::size_t i = 0; i < kSpecs.size(); ++i) {
      const double paper = rig_case.bypass_open ? kPaperOpen[i] : kPaperClosed[i];
      std::printf("| %s | %s | %.0f | %.2f | %.2f | %.2f | %s |\n", kSpecs[i].c_str(),
                  rig_case.file, paper, r.simulation[i], r.prediction1[i], r.r2_prediction1[i],
                  r.status[i].c_str());
      EXPECT_NE(r.status[i], "failed") << kSpecs[i] << " on " << rig_case.file;
      EXPECT_TRUE(std::isfinite(r.simulation[i])) << kSpecs[i] << " on " << rig_case.file;
    }
    // The noise model's peaks: which lies nearest the pumping frequency, and how far.
    const Peak* nearest = nullptr;
    for (const Peak& p : r.bj_peaks) {
      if (nearest == nullptr || std::abs(p.frequency_hz - r.pumping_hz) <
                                    std::abs(nearest->frequency_hz - r.pumping_hz)) {
        nearest = &p;
      }
    }
    std::printf("| BJ(3,3,4,4,1) noise model peaks | %s |", rig_case.file);
    for (const Peak& p : r.bj_peaks) {
      std::printf(" %.2f Hz (%.1f dB)", p.frequency_hz, p.prominence_db);
    }
    std::printf(" |\n");
    const bool found = nearest != nullptr && std::abs(nearest->frequency_hz - r.pumping_hz) <= 2.0;
    std::printf("| BJ noise model peak within 2 Hz of %.1f Hz | %s | %s |\n", r.pumping_hz,
                rig_case.file, found ? "yes" : "no");
    // docs/paper_reproduction.md: with the lab's physically justified disturbances the pump puts
    // a line of nanometres into the displacement, far below the linear models' coloured output
    // error, and BJ's noise model does not show it (the next two tests say why). If this fails,
    // that finding changed: update the document.
    if (rig_case.lab) {
      EXPECT_FALSE(found) << rig_case.file;
    }
  }
  // What the disturbances put into the identification run: the lab rig's response minus the
  // plain rig's to the same drive and noise stream (the transducer noise is the same realisation).
  const double fs = 1024.0;
  for (std::size_t plain = 0; plain < results.size(); plain += 2) {
    const Eigen::VectorXd d = results[plain + 1].y - results[plain].y;
    const double total = std::sqrt(d.squaredNorm() / static_cast<double>(d.size()));
    const double pump = BandRms(d, fs, 200.0, 235.0), mains = BandRms(d, fs, 49.5, 50.5);
    const double residual =
        (1.0 - results[plain + 1].simulation[3] / 100.0) * results[plain + 1].output_rms;
    std::printf(
        "| disturbance in the identification run | %s | rms %.3g m, 200-235 Hz %.3g m, "
        "49.5-50.5 Hz %.3g m; output rms %.3g m, BJ's simulation error rms %.3g m |\n",
        kRigs[plain + 1].file, total, pump, mains, results[plain + 1].output_rms, residual);
    // The disturbances are there (the pickup's line is its 2.5 µm peak, 1.8 µm rms, times the
    // loop's sensitivity near 1), and far below the linear models' output error.
    EXPECT_GT(mains, 1e-6);
    EXPECT_LT(total, 0.1 * residual);
  }
}

// The pump ripple's way from the supply port into the identification run (docs/rig_sim.md,
// "Disturbances", and docs/paper_reproduction.md, "BJ's noise model and the pump"): the lab rig
// (throttle closed) plays the campaign's identification run with the supply ripple on and off,
// everything else (drive, noise stream, the other disturbances) the same, so the difference of
// the true piston positions is what the ripple alone did to the motion.
//
// While the valve moves, the flow through the open supply land K_v x_v sqrt(P_s - p) changes by
// the fraction ε = a_1 / (2 (P_s - p_T)) (0.27 %) at f_p: the load flow, and so the velocity, is
// modulated, v(t) (1 + ε sin ω_p t). The product of a broadband v (the excitation reaches 150 Hz)
// and the line is sidebands f_p ± 0..150 Hz, about ε v_rms / (√2 ω_p) of displacement, and no
// line. A line at f_p needs a flow at f_p that does not depend on the motion: the common-mode
// flow through the underlap, which a double-rod actuator at mid-stroke turns into force only by
// the asymmetry of the two chambers' lands at the rest offset (a few per cent).
TEST(PaperTables, ThePumpRippleReachesTheDisplacementAsSidebandsNotAsALine) {
  const rig_sim::Msp25Config lab = LoadRig("msp25_lab");
  const double fs = lab.rates.output_hz, fp = rig_sim::PumpingFrequencyHz(lab);
  const double fc = lab.transducers.anti_alias_cutoff_ratio * fs;
  // 4th-order Butterworth: |AA(f)| = 1 / sqrt(1 + (f / f_c)^8).
  const auto aa = [fc](double f) { return 1.0 / std::sqrt(1.0 + std::pow(f / fc, 8.0)); };
  std::printf("anti-alias gain: %.1f Hz %.3f, %.1f Hz %.3f, %.1f Hz %.4f (aliased to %.1f Hz)\n",
              fp, aa(fp), 2.0 * fp, aa(2.0 * fp), 3.0 * fp, aa(3.0 * fp), fs - 3.0 * fp);
  const services::CampaignSettings settings =
      services::LoadCampaignSettings(testing::SourcePath("config/campaigns/default.yaml"));
  double sidebands_by_tolerance[2] = {0.0, 0.0};
  int run = 0;
  // solver.relative_tolerance 1e-4 (the rig's) and 1e-6: the ripple's effect on the motion is a
  // few kPa in the chambers, near the 1e-4 tolerance of 14 MPa; the test shows it is resolved.
  for (double rtol : {1e-4, 1e-6}) {
    rig_sim::Msp25Config on = lab;
    on.solver.relative_tolerance = rtol;
    rig_sim::Msp25Config off = on;
    off.disturbances.supply_ripple.enabled = false;
    rig_sim::Msp25Rig rig_on(on), rig_off(off);
    const Eigen::VectorXd u = services::IdentificationDrive(settings, fs, rig_on.limits());
    const std::uint64_t stream = settings.noise_seed * 1000;
    const rig_sim::Msp25Trace a = rig_on.PlayTrace(u, fs, {stream});
    const rig_sim::Msp25Trace b = rig_off.PlayTrace(u, fs, {stream});
    const Eigen::VectorXd dx = a.position_m - b.position_m;
    // Whole periods of f_p: 0.5 s in, 29 s long (6307.5 periods; the single-bin leakage of the
    // half period is 1e-4 of the line).
    const Eigen::Index from = 512, n = dx.size() - 1024;
    const double line = std::abs(Line(dx, from, n, fp, fs));
    const double sidebands = BandRms(dx, fs, 60.0, 375.0);
    const double v_rms =
        std::sqrt(a.velocity_m_s.squaredNorm() / static_cast<double>(a.velocity_m_s.size()));
    const double epsilon = lab.disturbances.supply_ripple.fundamental_pa /
                           (2.0 * (lab.supply.supply_pressure_pa - lab.supply.return_pressure_pa));
    const double estimate = epsilon * v_rms / (std::sqrt(2.0) * 2.0 * kPi * fp);
    const Eigen::VectorXd dp = a.pressure_a_pa - a.pressure_b_pa;
    const Eigen::VectorXd df = a.response.force_n - b.response.force_n;
    std::printf(
        "rtol %.0e: ripple in the true position: line at %.1f Hz %.3g m, 60-375 Hz %.3g m rms "
        "(modulation estimate %.3g m, v rms %.3g m/s); in p_A a line of %.3g Pa, in p_A - p_B "
        "%.3g Pa; in the load cell's force a line of %.3g N\n",
        rtol, fp, line, sidebands, estimate, v_rms,
        std::abs(Line(a.pressure_a_pa, from, n, fp, fs)), std::abs(Line(dp, from, n, fp, fs)),
        std::abs(Line(df, from, n, fp, fs)));
    // Measured 8.7 nm (1e-4) and 7.3 nm (1e-6). A fully differential common-mode flow (the
    // chambers' lands as asymmetric as they can be) would give G_s a_1 / (A ω_p) = 67 nm.
    EXPECT_LT(line, 3e-8);
    // Measured 1.7x the estimate: the lower sidebands lie near the oil column (153 Hz), whose
    // resonance the estimate leaves out, and the difference also holds the loop's reaction.
    EXPECT_GT(sidebands, 0.5 * estimate);
    EXPECT_LT(sidebands, 4.0 * estimate);
    sidebands_by_tolerance[run++] = sidebands;
  }
  // Measured 0.675 µm and 0.620 µm.
  EXPECT_NEAR(sidebands_by_tolerance[0], sidebands_by_tolerance[1],
              0.15 * sidebands_by_tolerance[1]);
}

// BJ(3,3,4,4,1)'s noise model on the lab rig (throttle closed) and the pump line: the residual
// spectrum has no line at f_p; the fitted H is the optimum (a start with a pole pair at f_p ends
// at the same loss, without a peak there); and the analysis can see a line where one is: added
// to the measured displacement, 3 µm at f_p stands out of the residual spectrum and BJ with two
// more noise poles and zeros, BJ(3,5,6,4,1), puts a peak on it, while BJ(3,3,4,4,1) spends its
// four noise poles on the colour of the model error even with a 10 µm line.
TEST(PaperTables, TheBoxJenkinsNoiseModelSpendsItsPolesOnTheModelErrorNotOnThePump) {
  const rig_sim::Msp25Config lab = LoadRig("msp25_lab");
  rig_sim::Msp25Rig rig(lab);
  const double fs = lab.rates.output_hz, fp = rig_sim::PumpingFrequencyHz(lab);
  const services::CampaignSettings settings =
      services::LoadCampaignSettings(testing::SourcePath("config/campaigns/default.yaml"));
  const Eigen::VectorXd u = services::IdentificationDrive(settings, fs, rig.limits());
  const Eigen::VectorXd measured = rig.Play(u, fs, {settings.noise_seed * 1000}).displacement_m;
  const auto near_fp = [fp](const std::vector<Peak>& peaks) {
    return std::any_of(peaks.begin(), peaks.end(),
                       [fp](const Peak& p) { return std::abs(p.frequency_hz - fp) <= 2.0; });
  };
  const auto print_peaks = [](const std::vector<Peak>& peaks) {
    for (const Peak& p : peaks) std::printf(" %.2f Hz (%.1f dB)", p.frequency_hz, p.prominence_db);
  };
  for (double added_m : {0.0, 3e-6, 10e-6}) {
    // The synthetic line (a positive control, not a rig property): at f_p, phase 0.3 rad.
    Eigen::VectorXd y = measured;
    for (Eigen::Index k = 0; k < y.size(); ++k) {
      y[k] += added_m * std::sin(2.0 * kPi * fp * static_cast<double>(k) / fs + 0.3);
    }
    const core::IoData data = core::IoData::Siso(u, y, 1.0 / fs);
    const Eigen::Index half = data.samples() / 2;
    const core::IoData est = data.Range(0, half).Detrended(core::Detrend::kMean);
    const core::IoData val = data.Range(half, data.samples()).Detrended(core::Detrend::kMean);
    const core::PolynomialEstimate oe = core::EstimatePem(est, core::PolynomialOrders::Oe(3, 4, 1));
    const core::PolynomialEstimate bj =
        core::EstimatePem(est, core::PolynomialOrders::Bj(3, 3, 4, 4, 1));
    // The residual spectra on validation (the first 0.5 s, the filters' start, left out): the
    // largest Welch bin within 0.5 Hz of f_p over the mean density 3-20 Hz either side.
    // 4096-sample segments (0.25 Hz), 6 of them: one bin scatters by about ±2 dB.
    const Eigen::Index skip = 512;
    const Eigen::VectorXd oe_residual =
        (val.output(0) - oe.model.Simulate(val.inputs())).tail(half - skip);
    const Eigen::VectorXd bj_innovations =
        bj.model.Residuals(val.output(0), val.inputs()).tail(half - skip);
    double prominence_db[2];
    for (int which = 0; which < 2; ++which) {
      const Eigen::VectorXd& r = which == 0 ? oe_residual : bj_innovations;
      correction::WelchOptions welch;
      welch.segment_length = 4096;
      const correction::PsdEstimate psd = correction::EstimatePsdWelch(r, fs, welch);
      double at = 0.0, around = 0.0;
      int count = 0;
      for (Eigen::Index k = 0; k < psd.density.size(); ++k) {
        const double off = std::abs(psd.frequency_hz[k] - fp);
        if (off <= 0.5) at = std::max(at, psd.density[k]);
        if (off >= 3.0 && off <= 20.0) {
          around += psd.density[k];
          ++count;
        }
      }
      prominence_db[which] = 10.0 * std::log10(at * count / around);
      if (added_m == 0.0) {
        // Where the residual's power lies (what the noise poles follow), 10 Hz bands.
        std::printf("added 0 um: %s PSD (m^2/Hz), 10 Hz bands centred at",
                    which == 0 ? "OE" : "BJ");
        for (double f : {5.0, 50.0, 100.0, 130.0, 160.0, 190.0, 217.5, 250.0, 300.0, 400.0}) {
          double sum = 0.0;
          int bins = 0;
          for (Eigen::Index k = 0; k < psd.density.size(); ++k) {
            if (std::abs(psd.frequency_hz[k] - f) <= 5.0) {
              sum += psd.density[k];
              ++bins;
            }
          }
          std::printf(" %.0f: %.2g", f, sum / bins);
        }
        std::printf("\n");
      }
      std::printf("added %.0f um: %s rms %.3g m, its line at f_p %.3g m, PSD at f_p %+.1f dB\n",
                  added_m * 1e6, which == 0 ? "OE(3,4,1) simulation residual" : "BJ innovations",
                  std::sqrt(r.squaredNorm() / static_cast<double>(r.size())),
                  std::abs(Line(r, 0, r.size(), fp, fs)), prominence_db[which]);
    }
    const std::vector<Peak> bj_peaks = NoiseModelPeaks(bj.model, fs);
    std::printf("added %.0f um: BJ(3,3,4,4,1) loss %.6g, noise poles", added_m * 1e6,
                bj.summary.loss);
    for (const auto& z : bj.model.NoisePoles()) {
      std::printf(" %.1f Hz r %.3f,", std::abs(std::arg(z)) * fs / (2.0 * kPi), std::abs(z));
    }
    std::printf(" peaks");
    print_peaks(bj_peaks);
    std::printf("\n");
    // Four noise poles are too few for the line and the model error's colour together.
    EXPECT_FALSE(near_fp(bj_peaks)) << "added " << added_m;

    if (added_m == 0.0) {
      // The lab rig itself: no line in either residual (measured +1.2 dB, +2.5 dB).
      EXPECT_LT(prominence_db[0], 6.0);
      EXPECT_LT(prominence_db[1], 6.0);
      // With two noise poles and zeros to spare there is still nothing at f_p to spend them on.
      const core::PolynomialEstimate bj6 =
          core::EstimatePem(est, core::PolynomialOrders::Bj(3, 5, 6, 4, 1));
      const std::vector<Peak> peaks6 = NoiseModelPeaks(bj6.model, fs);
      std::printf("added 0 um: BJ(3,5,6,4,1) loss %.6g, peaks", bj6.summary.loss);
      print_peaks(peaks6);
      std::printf("\n");
      EXPECT_FALSE(near_fp(peaks6));
      // Starts with a pole pair at f_p (radius 0.99 and 0.998, zeros 0.02 inside): D = that pair
      // times the estimate's model-error pair (the complex pair of the largest imaginary part,
      // near 160 Hz) or its other two poles (two real ones on the integrator of issue 17's fifth
      // pass, a pair at 2.8 Hz on order 4 with one spool substep: both the low-frequency colour),
      // C = the zero pair times the estimate's real zero. Levenberg-Marquardt from there ends at
      // the estimate's loss (within 1e-6) without a peak at f_p: there is no lower optimum with
      // the pump in H.
      const double theta = 2.0 * kPi * fp / fs;
      std::vector<std::complex<double>> poles;
      for (const auto& z : bj.model.NoisePoles()) poles.push_back(z);
      std::sort(poles.begin(), poles.end(), [](const auto& a, const auto& b) {
        return std::abs(a.imag()) > std::abs(b.imag());
      });
      ASSERT_EQ(poles.size(), 4u);
      ASSERT_GT(std::abs(poles[0].imag()), 1e-9);  // a conjugate pair first
      const std::vector<std::complex<double>> pair(poles.begin(), poles.begin() + 2);
      const std::vector<std::complex<double>> reals(poles.begin() + 2, poles.end());
      std::complex<double> real_zero = 0.0;
      for (const auto& z : bj.model.NoiseZeros()) {
        if (std::abs(z.imag()) <= 1e-9) real_zero = z;
      }
      ASSERT_EQ(pair.size(), 2u);
      ASSERT_EQ(reals.size(), 2u);
      for (double radius : {0.99, 0.998}) {
        for (const bool with_pair : {true, false}) {
          const std::vector<std::complex<double>>& other = with_pair ? pair : reals;
          Eigen::VectorXcd d_roots(4), c_roots(3);
          d_roots << std::polar(radius, theta), std::polar(radius, -theta), other[0], other[1];
          c_roots << std::polar(radius - 0.02, theta), std::polar(radius - 0.02, -theta), real_zero;
          const core::PolynomialModel start = core::PolynomialModel::Siso(
              bj.model.a(), bj.model.b(), core::PolyFromRoots(c_roots),
              core::PolyFromRoots(d_roots), bj.model.f(), bj.model.nk(), 1.0 / fs);
          const core::PolynomialEstimate refined = core::RefinePem(est, start);
          const std::vector<Peak> peaks = NoiseModelPeaks(refined.model, fs);
          std::printf("start with poles at f_p, r %.3f, with the %s: loss %.4g -> %.6g, peaks",
                      radius, with_pair ? "complex pair" : "other two poles",
                      core::PredictionErrorLoss(start, est), refined.summary.loss);
          print_peaks(peaks);
          std::printf("\n");
          EXPECT_GE(refined.summary.loss, bj.summary.loss * (1.0 - 1e-6));
          EXPECT_FALSE(near_fp(peaks));
        }
      }
    } else if (added_m == 3e-6) {
      // A line the analysis must see: out of both residual spectra (measured +16.5, +17.7 dB),
      // and in BJ's H given two more poles and zeros (a peak at f_p, measured 38 dB).
      EXPECT_GT(prominence_db[0], 10.0);
      EXPECT_GT(prominence_db[1], 10.0);
      const core::PolynomialEstimate bj6 =
          core::EstimatePem(est, core::PolynomialOrders::Bj(3, 5, 6, 4, 1));
      const std::vector<Peak> peaks6 = NoiseModelPeaks(bj6.model, fs);
      std::printf("added 3 um: BJ(3,5,6,4,1) loss %.6g, peaks", bj6.summary.loss);
      print_peaks(peaks6);
      std::printf("\n");
      EXPECT_TRUE(near_fp(peaks6));
    }
  }
}

}  // namespace
}  // namespace rigloop
