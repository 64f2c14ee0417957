// Acceptance of the in-process campaign (excitation, identification of the paper's candidate
// set, inverse, iterations) on the simulated MSP25 rig (CVODE) with the bundled 60 s road
// reference, and on transfer-function plants (non-minimum phase, a deliberately wrong model).
// The numbers these tests print are the ones quoted in docs/correction.md.
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "correction/correction_session.hpp"
#include "correction/reference_synthesis.hpp"
#include "rig_sim/msp25_rig.hpp"
#include "rig_sim/transfer_function_plant.hpp"
#include "services/campaign/campaign.hpp"
#include "services/campaign/local_identifier.hpp"
#include "services/campaign/reference_csv.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

rig_sim::Msp25Config RigConfig(bool bypass_open) {
  rig_sim::Msp25Config config;
  config.rig_id = bypass_open ? "msp25-sim-bypass-open" : "msp25-sim-bypass-closed";
  config.bypass.open = bypass_open;
  config.damper.present = true;
  return config;
}

// First iteration index with e_rel <= threshold, or -1.
int IterationsTo(const CampaignResult& r, double threshold) {
  for (const auto& it : r.iterations) {
    if (!it.rolled_back && it.metrics.rel_rms_error_percent <= threshold) return it.index;
  }
  return -1;
}

void Print(const std::string& name, const CampaignResult& r) {
  std::printf("[%s] method %s, model %s (validation fit %.2f %%), status %s, replays %d, "
              "best e_rel %.4f %%, noise floor %.4f %%, iterations to 5/1/0.2 %%: %d/%d/%d\n",
              name.c_str(), ToString(r.method).c_str(), r.model_spec.c_str(), r.model_fit,
              ToString(r.outcome).c_str(), r.replays, r.final_rel_rms_error_percent, r.noise_floor_percent,
              IterationsTo(r, 5.0), IterationsTo(r, 1.0), IterationsTo(r, 0.2));
  std::printf("[%s] wall %.1f s: identification %.2f s, inversion %.3f s, one iteration %.2f s; %s\n",
              name.c_str(), r.wall_s, r.identification_s, r.inversion_s, r.iteration_mean_s,
              r.convergence_check.message.c_str());
  for (const auto& it : r.iterations) {
    std::printf("[%s]   iteration %d: e_rel %.4f %%, peak error %.4f mm, drive peak %.2f mm, "
                "gain %.2f%s%s\n",
                name.c_str(), it.index, it.metrics.rel_rms_error_percent,
                it.metrics.peak_error_m * 1e3, it.metrics.drive_peak_m * 1e3, it.gain,
                it.clipped ? ", clipped" : "", it.rolled_back ? ", rolled back" : "");
  }
  std::fflush(stdout);
}

Eigen::VectorXd BundledReference(double rate_hz) {
  return ReadReferenceCsv(rigloop::testing::SourcePath("config/references/road_profile_60s.csv"),
                          rate_hz)
      .values;
}

// The settings of a campaign on the MSP25 (the tests' own, which their expectations read).
CampaignSettings Msp25Settings(bool bypass_open, CorrectionMethod method, double tolerance) {
  CampaignSettings settings;
  settings.campaign_id = std::string(bypass_open ? "open-" : "closed-") + ToString(method);
  settings.method = method;
  settings.correction.tolerance_percent = tolerance;
  settings.correction.max_iterations = 10;
  if (tolerance == 0) settings.correction.stall_threshold = 0.0;  // run to the floor
  return settings;
}

CampaignResult RunOnMsp25(bool bypass_open, const CampaignSettings& settings) {
  rig_sim::Msp25Rig rig(RigConfig(bypass_open));
  PlantRigPort port(rig, "msp25");
  LocalIdentifier identifier;
  CampaignRunner runner(port, identifier, settings);
  const CampaignResult result = runner.Run(BundledReference(rig.sample_rate_hz()));
  Print(settings.campaign_id + (settings.correction.tolerance_percent == 0 ? "-floor" : ""),
        result);
  return result;
}

CampaignResult RunOnMsp25(bool bypass_open, CorrectionMethod method, double tolerance) {
  return RunOnMsp25(bypass_open, Msp25Settings(bypass_open, method, tolerance));
}

class CampaignOnMsp25 : public ::testing::TestWithParam<bool> {};

// Parametric convergence: e_rel <= 0.2 % within 3 correction iterations, falling every time.
TEST_P(CampaignOnMsp25, ParametricReachesTwoTenthsPercentWithinThreeIterations) {
  const CampaignResult r = RunOnMsp25(GetParam(), CorrectionMethod::kParametric, 0.2);
  EXPECT_EQ(r.outcome, CampaignOutcome::kConverged) << r.message;
  EXPECT_TRUE(r.convergence_check.ok) << r.convergence_check.message;
  const int to_tolerance = IterationsTo(r, 0.2);
  EXPECT_GE(to_tolerance, 1);
  EXPECT_LE(to_tolerance, 3);
  ASSERT_GE(r.iterations.size(), 2u);
  for (std::size_t k = 1; k < r.iterations.size(); ++k) {
    EXPECT_LT(r.iterations[k].metrics.rel_rms_error_percent,
              r.iterations[k - 1].metrics.rel_rms_error_percent)
        << "iteration " << k;
    EXPECT_FALSE(r.iterations[k].clipped);
  }
  // + the identification run: on a road the nonlinear model fitted to iteration 0 makes the
  // first correction, in place of the replay around the trajectory (docs/correction.md, "One
  // replay fewer on a road")
  EXPECT_EQ(r.replays, static_cast<int>(r.iterations.size()) + 1);
  EXPECT_EQ(r.replays_to_tolerance, r.replays);
  EXPECT_EQ(r.final_drive_m.size(), 61440);
}

// Floor and baseline: with tolerance 0 and 10 iterations the parametric method ends within 3x
// the noise floor; the FRF baseline on the same rig and reference ends higher.
TEST_P(CampaignOnMsp25, ParametricFloorIsNearTheNoiseFloorAndBelowTheFrfBaseline) {
  const CampaignSettings settings = Msp25Settings(GetParam(), CorrectionMethod::kParametric, 0.0);
  const CampaignResult parametric = RunOnMsp25(GetParam(), settings);
  const CampaignResult frf = RunOnMsp25(GetParam(), CorrectionMethod::kFrf, 0.0);
  ASSERT_NE(parametric.outcome, CampaignOutcome::kFailed) << parametric.message;
  ASSERT_NE(frf.outcome, CampaignOutcome::kFailed) << frf.message;
  ASSERT_GT(parametric.noise_floor_percent, 0.0);
  EXPECT_LE(parametric.final_rel_rms_error_percent, 3.0 * parametric.noise_floor_percent);
  EXPECT_LT(parametric.final_rel_rms_error_percent, frf.final_rel_rms_error_percent);
  // identification run + 11 iterations (the 10 and u_0), and where the run ends at the floor by
  // the replay scatter the best drive's floor_replays repeats (docs/correction.md, "Stopping at
  // the floor"): the open rig does on the integrator of 2026-12-17 (order 4, one spool substep;
  // iterations 9 and 10 not better than the best, within the scatter, then two repeats: 14
  // replays, at_floor); it ran its 10 iterations in 12 before.
  const int repeats = parametric.outcome == CampaignOutcome::kAtFloor
                          ? settings.correction.floor_replays
                          : 0;
  EXPECT_LE(parametric.replays, 12 + repeats);
  EXPECT_LE(frf.replays, 12);
}

INSTANTIATE_TEST_SUITE_P(BypassClosedAndOpen, CampaignOnMsp25, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "BypassOpen" : "BypassClosed"; });

// A transfer-function rig: a 20 Hz, zeta 0.4 loop at 1024 Hz, unit DC gain, one sample of delay.
// With nmp_zero > 1, B = c (1 - nmp_zero q^-1): a non-minimum-phase zero at z = nmp_zero.
rig_sim::TransferFunctionPlantConfig LoopPlant(double nmp_zero) {
  const double fs = 1024.0, wn = 2.0 * std::numbers::pi * 20.0 / fs, zeta = 0.4;
  const double r = std::exp(-zeta * wn), theta = wn * std::sqrt(1.0 - zeta * zeta);
  rig_sim::TransferFunctionPlantConfig c;
  c.rig_id = "tf-loop";
  c.sample_rate_hz = fs;
  c.a = Eigen::Vector3d(1.0, -2.0 * r * std::cos(theta), r * r);
  const double a1 = c.a.sum();
  c.b = nmp_zero > 1.0 ? Eigen::Vector2d(a1 / (1.0 - nmp_zero), -a1 * nmp_zero / (1.0 - nmp_zero))
                       : Eigen::Vector2d(0.5 * a1, 0.5 * a1);
  c.delay = 1;
  c.noise_std = 2e-6;
  return c;
}

Eigen::VectorXd ShortReference(std::uint64_t seed) {
  correction::RoadReferenceOptions o;
  o.duration_s = 20.0;
  o.seed = seed;
  return correction::SynthesizeRoadReference(o);
}

CampaignSettings TfSettings() {
  CampaignSettings s;
  s.candidates = {"oe:2,2,1", "arx:2,2,1"};
  s.correction.max_iterations = 6;
  return s;
}

// The identified B has a zero outside the unit circle and the iteration still converges.
TEST(CampaignOnTransferFunctionPlant, ConvergesWithANonMinimumPhaseModel) {
  rig_sim::TransferFunctionPlant plant(LoopPlant(1.6));
  PlantRigPort port(plant, "tf");
  LocalIdentifier identifier;
  CampaignSettings settings = TfSettings();
  settings.correction.initial_drive = correction::InitialDrive::kReference;  // make it iterate
  CampaignRunner runner(port, identifier, settings);
  const CampaignResult r = runner.Run(ShortReference(5));
  Print("tf-nmp", r);
  ASSERT_GE(r.identification.chosen, 0);
  const auto& b = r.identification.models[static_cast<std::size_t>(r.identification.chosen)]
                      .coefficients.b;
  ASSERT_EQ(b.size(), 2);
  const double zero = -b[1] / b[0];
  EXPECT_GT(std::abs(zero), 1.0) << "identified zero " << zero;
  EXPECT_NEAR(zero, 1.6, 0.05);
  EXPECT_EQ(r.outcome, CampaignOutcome::kConverged) << r.message;
  EXPECT_GE(IterationsTo(r, 0.2), 1);
  for (std::size_t k = 1; k < r.iterations.size(); ++k) EXPECT_FALSE(r.iterations[k].rolled_back);
}

// Wraps LocalIdentifier and scales the chosen model's gain: a deliberately wrong model.
class ScaledIdentifier final : public IdentifierPort {
 public:
  explicit ScaledIdentifier(double scale) : scale_(scale) {}
  IdentificationOutcome Identify(const IdentificationJob& job) override {
    IdentificationOutcome out = inner_.Identify(job);
    if (out.chosen >= 0) out.models[static_cast<std::size_t>(out.chosen)].coefficients.b *= scale_;
    return out;
  }

 private:
  LocalIdentifier inner_;
  double scale_;
};

// A model with a third of the true gain makes every correction three times too large: the
// first correction is rolled back with the gain halved, and the campaign ends converged or
// diverged, never running away (bounded replays, best drive never worse than u_0).
TEST(CampaignOnTransferFunctionPlant, AModelAThirdOfTheGainRollsBackAndNeverRunsAway) {
  rig_sim::TransferFunctionPlant plant(LoopPlant(0.0));
  PlantRigPort port(plant, "tf");
  ScaledIdentifier identifier(1.0 / 3.0);
  CampaignSettings settings = TfSettings();
  settings.candidates = {"oe:2,2,1"};
  settings.correction.initial_drive = correction::InitialDrive::kReference;
  settings.correction.max_iterations = 10;
  CampaignRunner runner(port, identifier, settings);
  const CampaignResult r = runner.Run(ShortReference(6));
  Print("tf-third-gain", r);
  ASSERT_GE(r.iterations.size(), 2u);
  EXPECT_TRUE(r.iterations[1].rolled_back);
  EXPECT_TRUE(r.outcome == CampaignOutcome::kConverged || r.outcome == CampaignOutcome::kDiverged)
      << ToString(r.outcome) << ": " << r.message;
  EXPECT_LE(r.replays, settings.correction.max_iterations + 3);  // + identification, trajectory
  EXPECT_LE(r.final_rel_rms_error_percent, r.iterations[0].metrics.rel_rms_error_percent);
  EXPECT_FALSE(r.convergence_check.ok) << "the check against the measured FRF must flag it: "
                                       << r.convergence_check.message;
}

// Counts plays; refuses nothing.
class CountingPort final : public RigPort {
 public:
  explicit CountingPort(rig_sim::Plant& plant) : inner_(plant, "tf") {}
  const RigInfoRecord& info() const override { return inner_.info(); }
  ResponseRecord Play(const DriveRecord& drive) override {
    ++plays;
    return inner_.Play(drive);
  }
  int plays = 0;

 private:
  PlantRigPort inner_;
};

TEST(CampaignOnTransferFunctionPlant, RefusesAReferenceBeyondTheLimitsBeforePlayingAnything) {
  rig_sim::TransferFunctionPlant plant(LoopPlant(0.0));
  CountingPort port(plant);
  LocalIdentifier identifier;
  CampaignRunner runner(port, identifier, TfSettings());
  Eigen::VectorXd r = ShortReference(7);
  r *= 3.0;  // 2.4 m/s peak against a 2 m/s limit
  try {
    runner.Run(r);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("velocity"), std::string::npos) << e.what();
  }
  EXPECT_EQ(port.plays, 0);
}

// Issue "One way in": a campaign selects through the same registry as `rigloop identify`, so the
// families the campaign's own parser did not know (iv4, ss with options, hw) are candidates too,
// each chosen when alone and each bringing the error to 0.2 % on the linear plant. (ss:2 with
// the default N4SID weighting fits this nearly noise-free, low-pass excited plant to 0.4 % only,
// and CVA to 92.7 %: a subspace weakness noted in docs/identification.md, not a campaign one.)
TEST(CampaignOnTransferFunctionPlant, EveryFamilyOfIdentifyIsACandidate) {
  for (const std::string spec : {"iv4:2,2,1", "ss:2,weighting=cva", "ssest:2", "hw:2,2,1"}) {
    rig_sim::TransferFunctionPlant plant(LoopPlant(0.0));
    PlantRigPort port(plant, "tf");
    LocalIdentifier identifier;
    CampaignSettings settings = TfSettings();
    settings.candidates = {spec};
    settings.correction.initial_drive = correction::InitialDrive::kReference;
    CampaignRunner runner(port, identifier, settings);
    const CampaignResult r = runner.Run(ShortReference(8));
    Print("tf-" + spec, r);
    EXPECT_EQ(r.model_spec, spec);
    EXPECT_GE(IterationsTo(r, 0.2), 1) << spec << ": " << r.message;
  }
}

// Records the steps a campaign announces, with what each callback saw.
class StepRecorder final : public CampaignObserver {
 public:
  void OnStepBegin(const std::string& what, double expected_s) override {
    events.push_back("begin " + what);
    expected.push_back(expected_s);
  }
  void OnStepEnd() override { events.push_back("end"); }
  void OnIteration(const correction::PendingDrive&, const Eigen::VectorXd&,
                   const correction::IterationRecord& record,
                   const correction::SessionState&) override {
    events.push_back("iteration " + std::to_string(record.index));
  }
  std::vector<std::string> events;
  std::vector<double> expected;
};

// Issue "The campaign report", item 4: every long step is announced and ended before its result,
// and from the second replay on it comes with an expected duration.
TEST(CampaignOnTransferFunctionPlant, AnnouncesEachLongStepBeforeItsResult) {
  rig_sim::TransferFunctionPlant plant(LoopPlant(0.0));
  PlantRigPort port(plant, "tf");
  LocalIdentifier identifier;
  CampaignSettings settings = TfSettings();
  settings.correction.initial_drive = correction::InitialDrive::kReference;
  settings.correction.max_iterations = 2;
  settings.correction.tolerance_percent = 0.0;
  settings.correction.stall_threshold = 0.0;
  // The replay around the trajectory is announced too (on a road the default plays none).
  settings.trajectory = TrajectoryIdentification::kSuperposed;
  CampaignRunner runner(port, identifier, settings);
  StepRecorder steps;
  const CampaignResult r = runner.Run(ShortReference(9), &steps);
  ASSERT_GE(r.iterations.size(), 2u);
  ASSERT_GE(steps.events.size(), 8u);
  EXPECT_EQ(steps.events[0].rfind("begin identification run (", 0), 0u) << steps.events[0];
  EXPECT_EQ(steps.events[1], "end");
  EXPECT_EQ(steps.events[2].rfind("begin fitting 2 candidates on ", 0), 0u) << steps.events[2];
  EXPECT_EQ(steps.events[3], "end");
  EXPECT_EQ(steps.events[4].rfind("begin replay of iteration 0 (", 0), 0u) << steps.events[4];
  EXPECT_EQ(steps.events[5], "end");
  EXPECT_EQ(steps.events[6].rfind("begin replay around the trajectory (", 0), 0u) << steps.events[6];
  EXPECT_EQ(steps.events[7], "end");
  ASSERT_GE(steps.events.size(), 12u);
  EXPECT_EQ(steps.events[8].rfind("begin fitting ", 0), 0u) << steps.events[8];
  EXPECT_NE(steps.events[8].find(" around the trajectory on "), std::string::npos) << steps.events[8];
  EXPECT_EQ(steps.events[9], "end");
  EXPECT_EQ(steps.events[10], "iteration 0");
  EXPECT_EQ(steps.events[11].rfind("begin replay of iteration 1 (", 0), 0u) << steps.events[11];
  EXPECT_GT(steps.expected[1], 0.0) << "the fit's expected time";
  EXPECT_GT(steps.expected[2], 0.0) << "the replays after the first come with an estimate";
}

// Orders the identification run cannot support are refused when the runner is made, naming the
// spec, before the excitation is played.
TEST(CampaignOnTransferFunctionPlant, ACandidateTooLargeForTheRunIsRefusedBeforePlaying) {
  rig_sim::TransferFunctionPlant plant(LoopPlant(0.0));
  CountingPort port(plant);
  LocalIdentifier identifier;
  CampaignSettings settings = TfSettings();
  settings.candidates = {"oe:2,2,1", "oe:9000,9000,1"};
  try {
    CampaignRunner runner(port, identifier, settings);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("oe:9000,9000,1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("too large for the data"), std::string::npos) << e.what();
  }
  EXPECT_EQ(port.plays, 0);
}

}  // namespace
}  // namespace rigloop::services
