// The seed paper's Tables 2 and 3 (bypass throttle open and closed, six structures, best fit %)
// on the simulated MSP25, plain and with a lab's disturbances (docs/paper_reproduction.md,
// "Tables 2 and 3"). Each rig gets a campaign's identification run, exactly as `rigloop campaign`
// plays it (config/campaigns/default.yaml's excitation, noise stream noise_seed * 1000), split in
// halves as issue 19 measured it (first half estimates, second half validates, each segment
// mean-removed), and the six structures are fitted through core::SelectModel, the path of
// `rigloop identify`. The test prints the table (stdout) and checks what the reproduction
// claims: every structure fits; on the lab rigs the Box-Jenkins noise model H = C/D of
// BJ(3,3,4,4,1) is examined for a spectral peak within 2 Hz of the pump's pumping frequency.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "core/fit_metrics.hpp"
#include "core/io_data.hpp"
#include "core/model_selection.hpp"
#include "core/polynomial_estimation.hpp"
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
    // docs/paper_reproduction.md: with the lab's physically justified disturbances the pump line
    // stays far below the linear models' output error, and BJ's noise model does not show it.
    // If this fails, that finding changed: update the document (and issue 19's acceptance).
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

// How large the pump ripple must be before BJ(3,3,4,4,1)'s noise model shows it (the default's
// multiples, the lab rig with the throttle closed): printed, for docs/paper_reproduction.md.
TEST(PaperTables, RippleAmplitudeAtWhichTheBoxJenkinsNoiseModelSeesThePump) {
  std::printf(
      "\n| ripple x default | a_1 bar | OE sim | BJ sim | BJ 1-step | BJ noise peaks (Hz, dB) |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (double scale : {1.0, 3.0, 10.0, 30.0}) {
    rig_sim::Msp25Config c = LoadRig("msp25_lab");
    auto& ripple = c.disturbances.supply_ripple;
    ripple.fundamental_pa *= scale;
    ripple.second_harmonic_pa *= scale;
    ripple.third_harmonic_pa *= scale;
    const RigResult r = Reproduce(c, {"oe:3,4,1", "bj:3,3,4,4,1"});
    std::printf("| %.0f | %.1f | %.2f | %.2f | %.2f |", scale, ripple.fundamental_pa / 1e5,
                r.simulation[0], r.simulation[1], r.prediction1[1]);
    for (const Peak& p : r.bj_peaks) std::printf(" %.2f (%.1f)", p.frequency_hz, p.prominence_db);
    std::printf(" |\n");
  }
}

}  // namespace
}  // namespace rigloop
