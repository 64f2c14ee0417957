// Tests of correction/multi_channel_session on coupled linear fake plants (2 x 2 two-post-like,
// 4 x 4 four-poster-like; tests/support/fake_multi_channel_plant.hpp): convergence per channel
// with the exact and a 20 % wrong model, the diagonal inverse against the full one on a strongly
// coupled plant, the per-channel safety property over random wrong models, roll-back and
// divergence, resume from the saved state, and bad input refused naming the channel.
#include "correction/multi_channel_session.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/drive_check.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "tests/support/eigen_compare.hpp"
#include "tests/support/fake_multi_channel_plant.hpp"
#include "tests/support/road_drives.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::FakeMultiChannelPlant;
using rigloop::testing::MakeFourPosterPlant;
using rigloop::testing::MakeTwoPostPlant;

constexpr double kFs = 512.0;
constexpr double kDuration = 16.0;
// 1 um of measurement noise on responses of 2-10 mm rms: a floor of 0.01-0.05 %, below the
// 0.1 % the tests ask.
constexpr double kNoise = 1e-6;

// Road-like drives (one seed per channel), 10 mm / 0.3 m/s peak, with the rig at rest for the
// first and last 1.5 s: longer than the session's 1 s taper, which every offered drive gets
// again (MakeSafeDrive). A recording whose drive moved within the taper could not be reached
// there: re-tapering the best drive on every offer leaves 0.17 % (two-post) to 0.31 %
// (four-poster) of error on these plants, whose body modes remember the first second
// (docs/correction.md, "Several channels").
Eigen::MatrixXd RoadDrives(Eigen::Index channels, std::uint64_t seed, double peak_m = 0.01) {
  return testing::RoadDrives(channels, kFs,
                             {.duration_s = kDuration, .first_seed = seed, .seed_step = 1,
                              .peak_displacement_m = peak_m, .peak_velocity_m_s = 30.0 * peak_m});
}

// The reference: the plant's noise-free response to road drives, so an exact drive exists.
Eigen::MatrixXd ReferenceOf(const FakeMultiChannelPlant& plant, std::uint64_t seed,
                            double peak_m = 0.01) {
  return plant.Simulate(RoadDrives(plant.channels(), seed, peak_m));
}

InverseOptions Band() {
  InverseOptions o;
  o.band_high_hz = 40.0;
  o.transition_hz = 20.0;
  return o;
}

std::shared_ptr<const MultiChannelInverse> InverseOf(const FakeMultiChannelPlant& plant,
                                                     const Eigen::MatrixXd& factor = {},
                                                     CouplingMode mode = CouplingMode::kFull) {
  return std::make_shared<const MultiChannelInverse>(MultiChannelInverse::Build(
      [&](const Eigen::VectorXd& w) { return plant.Response(w, factor); },
      static_cast<Eigen::Index>(kDuration * kFs), kFs, Band(), mode));
}

MultiChannelOptions Options(double tolerance_percent, int max_iterations) {
  MultiChannelOptions o;
  o.tolerance_percent = tolerance_percent;
  o.max_iterations = max_iterations;
  return o;
}

// Runs a session to its end on the plant (replay i with noise stream i).
void PlayToTheEnd(MultiChannelSession& session, FakeMultiChannelPlant& plant) {
  RunMultiChannelSession(session, [&](const MultiChannelPendingDrive& d) {
    return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
  });
}

std::string History(const MultiChannelSession& s) {
  std::ostringstream out;
  for (const MultiChannelRecord& r : s.history()) {
    out << "  it " << r.index << (r.rolled_back ? " (rolled back)" : "") << ":";
    for (double e : r.metrics.rel_rms_error_percent) out << " " << e;
    out << "\n";
  }
  out << "  " << s.message();
  return out.str();
}

// 20 % wrong in every entry, in a fixed pattern of too large and too small.
Eigen::MatrixXd TwentyPercentWrong(Eigen::Index n) {
  Eigen::MatrixXd f(n, n);
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::Index c = 0; c < n; ++c) f(r, c) = (r + 2 * c) % 3 == 0 ? 1.2 : 0.8;
  }
  return f;
}

TEST(MultiChannelSession, ConvergesPerChannelWithTheExactModel) {
  for (int n : {2, 4}) {
    FakeMultiChannelPlant plant =
        n == 2 ? MakeTwoPostPlant(kFs, 0.6, kNoise) : MakeFourPosterPlant(kFs, kNoise);
    MultiChannelSession session(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                                Options(0.1, 6), InverseOf(plant));
    PlayToTheEnd(session, plant);
    std::cout << n << " x " << n << ", exact model:\n" << History(session) << "\n";
    EXPECT_EQ(session.status(), SessionStatus::kConverged) << History(session);
    const MultiChannelRecord& last = session.history().back();
    for (double e : last.metrics.rel_rms_error_percent) EXPECT_LE(e, 0.1);
    // u_0 is off by the regularisation's bias (lambda / sigma_min^2, up to 0.13 at DC on the
    // coupled two-post plant, on a small part of the reference's spectrum): 0.2-0.6 %; each
    // correction leaves that fraction of the last error. Measured: 1 correction; 2 allowed.
    EXPECT_LE(last.index, 2) << History(session);
    EXPECT_TRUE(plant.violations().empty());
  }
}

// A model 20 % wrong: uniformly (every entry 1.2 or 0.8 times the truth: a contraction factor
// of 1 - 1/1.2 = 0.17 or 1 - 1/0.8 = 0.25 per correction), or entry by entry in a fixed pattern
// that makes the coupling too weak where the diagonal is too strong (the harder case: the
// largest singular value of I - L G over the band's interior is 0.5-0.6 on these plants).
TEST(MultiChannelSession, ConvergesPerChannelWithATwentyPercentWrongModel) {
  struct Case {
    int n;
    const char* what;
    double uniform;  // 0: the entry-by-entry pattern
  };
  for (const Case& c :
       {Case{2, "uniform 1.2", 1.2}, Case{2, "uniform 0.8", 0.8}, Case{4, "uniform 1.2", 1.2},
        Case{2, "pattern", 0.0}, Case{4, "pattern", 0.0}}) {
    FakeMultiChannelPlant plant =
        c.n == 2 ? MakeTwoPostPlant(kFs, 0.3, kNoise) : MakeFourPosterPlant(kFs, kNoise);
    const Eigen::MatrixXd factor =
        c.uniform > 0 ? Eigen::MatrixXd::Constant(c.n, c.n, c.uniform) : TwentyPercentWrong(c.n);
    const auto inverse = InverseOf(plant, factor);
    const Eigen::VectorXd interior = (inverse->active_band().array() >= 1.0 - 1e-12).cast<double>();
    const MatrixConvergenceReport check =
        inverse->CheckConvergence(InverseOf(plant)->ModelResponse(), 1.0, interior);
    MultiChannelSession session(ReferenceOf(plant, 5), kFs, plant.drives(), plant.responses(),
                                Options(0.1, 10), inverse);
    PlayToTheEnd(session, plant);
    std::cout << c.n << " x " << c.n << ", 20 % wrong model, " << c.what << " (" << check.message
              << "):\n"
              << History(session) << "\n";
    EXPECT_EQ(session.status(), SessionStatus::kConverged) << c.what << "\n" << History(session);
    for (double e : session.history().back().metrics.rel_rms_error_percent) EXPECT_LE(e, 0.1);
    // What the convergence check promises: each correction multiplies the error's spectrum by at
    // most sigma = max sigma_max(Q(I - L G)) per bin, so 0.1 % is reached from u_0's error e_0
    // within ceil(log(0.1 / e_0) / log(sigma)) corrections; one more for what the per-bin bound
    // does not see (the noise, 0.02-0.03 % here, and the evaluation window's edges).
    // Measured: 3, 4, 3, 8 and 6 corrections against bounds of 4, 5, 4, 10 and 10.
    const double e0 = session.history().front().worst_percent;
    const int bound =
        static_cast<int>(std::ceil(std::log(0.1 / e0) / std::log(check.max_factor))) + 1;
    EXPECT_LE(session.history().back().index, bound) << c.what << "\n" << History(session);
  }
}

TEST(MultiChannelSession, TheDiagonalInverseIsAtLeastTwiceWorseOnAStronglyCoupledPlant) {
  // Coupling 0.7: the off-diagonal terms reach the diagonal's near the heave mode. Both sessions
  // get the exact model and the same 5 corrections; the full one converges, the diagonal one
  // (each drive from its own channel) ends at least 2x worse in its worst channel, or diverges.
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.7, kNoise);
  const Eigen::MatrixXd reference = ReferenceOf(plant, 7);
  MultiChannelSession full(reference, kFs, plant.drives(), plant.responses(), Options(0.1, 5),
                           InverseOf(plant));
  PlayToTheEnd(full, plant);
  FakeMultiChannelPlant same = MakeTwoPostPlant(kFs, 0.7, kNoise);
  MultiChannelSession diagonal(reference, kFs, same.drives(), same.responses(), Options(0.1, 5),
                               InverseOf(same, {}, CouplingMode::kDiagonal));
  PlayToTheEnd(diagonal, same);
  std::cout << "full:\n" << History(full) << "\ndiagonal:\n" << History(diagonal) << "\n";
  EXPECT_EQ(full.status(), SessionStatus::kConverged) << History(full);
  EXPECT_TRUE(diagonal.status() == SessionStatus::kDiverged ||
              diagonal.best_error_percent() >= 2.0 * full.best_error_percent())
      << History(diagonal);
}

TEST(MultiChannelSession, NoOfferedDriveChannelEverExceedsItsLimits) {
  // Property over seeded random cases: random coupling, a random wrong model (every entry scaled
  // by 0.3 .. 2.5, one case in five with a sign flipped), limits just above or below what the
  // exact drive needs, both the clip and the scale policy. Every offered drive is checked with
  // core::CheckDrive against each channel's (1 - margin) limits before it is played, and the
  // plant checks it again against the limits themselves.
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int offered = 0, clipped = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const int n = trial % 3 == 2 ? 4 : 2;
    const double coupling = 0.7 * unit(rng);
    core::RigLimits limits;
    // The exact drive peaks at 10 mm and 0.3 m/s: limits from 8 to 16 mm and 0.25 to 0.5 m/s.
    limits.stroke_m = 0.008 + 0.008 * unit(rng);
    limits.velocity_m_s = 0.25 + 0.25 * unit(rng);
    FakeMultiChannelPlant plant = n == 2 ? MakeTwoPostPlant(kFs, coupling, kNoise, limits)
                                         : MakeFourPosterPlant(kFs, kNoise, limits);
    Eigen::MatrixXd factor(n, n);
    for (Eigen::Index i = 0; i < factor.size(); ++i) factor.data()[i] = 0.3 + 2.2 * unit(rng);
    if (trial % 5 == 4) factor(0, 0) = -factor(0, 0);
    MultiChannelOptions options = Options(0.0, 4);
    options.safety.policy = trial % 2 == 0 ? SafetyPolicy::kClip : SafetyPolicy::kScale;
    MultiChannelSession session(ReferenceOf(plant, 100 + static_cast<std::uint64_t>(trial)), kFs,
                                plant.drives(), plant.responses(), options,
                                InverseOf(plant, factor));
    RunMultiChannelSession(session, [&](const MultiChannelPendingDrive& d) {
      ++offered;
      clipped += d.clipped ? 1 : 0;
      core::RigLimits reduced = limits;
      reduced.stroke_m *= 1.0 - options.safety.margin;
      reduced.velocity_m_s *= 1.0 - options.safety.margin;
      for (Eigen::Index c = 0; c < d.drive_m.cols(); ++c) {
        const core::DriveVerdict v = core::CheckDrive(d.drive_m.col(c), kFs, kFs, reduced);
        EXPECT_TRUE(v.accepted) << "trial " << trial << ", iteration " << d.index << ", channel "
                                << c << ": " << v.message;
      }
      return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
    });
    EXPECT_TRUE(plant.violations().empty())
        << "trial " << trial << ": " << plant.violations().front();
  }
  // The property was exercised: limits bound in a good part of the drives.
  EXPECT_GT(offered, 30);
  EXPECT_GT(clipped, 5);
  std::cout << offered << " drives offered, " << clipped << " scaled or clipped\n";
}

TEST(MultiChannelSession, AClippedChannelIsNamedInTheNote) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  std::vector<DriveChannelLimits> drives = plant.drives();
  drives[1].limits.stroke_m = 0.006;  // below the 10 mm the exact drive needs
  MultiChannelSession session(ReferenceOf(plant, 3), kFs, drives, plant.responses(),
                              Options(0.1, 2), InverseOf(plant));
  const MultiChannelPendingDrive& d = session.pending();
  EXPECT_TRUE(d.clipped);
  EXPECT_NE(d.note.find("drive channel 'drive1': drive clipped"), std::string::npos) << d.note;
  EXPECT_EQ(d.note.find("'drive0'"), std::string::npos) << d.note;
  EXPECT_LT(d.drive_m.col(1).cwiseAbs().maxCoeff(), 0.006);
  EXPECT_DOUBLE_EQ(d.scale[0], 1.0);
}

// Without learning (with it the rolled-back step teaches the sign: multi_channel_learning_test).
TEST(MultiChannelSession, AWrongSignModelRollsBackAndEndsDivergedKeepingTheBest) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  MultiChannelOptions options = Options(0.1, 10);
  options.learning.mode = MatrixLearningMode::kNone;
  MultiChannelSession session(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                              options, InverseOf(plant, -Eigen::MatrixXd::Ones(2, 2)));
  PlayToTheEnd(session, plant);
  ASSERT_EQ(session.status(), SessionStatus::kDiverged) << History(session);
  ASSERT_EQ(session.history().size(), 3u);
  EXPECT_TRUE(session.history()[1].rolled_back);
  EXPECT_TRUE(session.history()[2].rolled_back);
  EXPECT_DOUBLE_EQ(session.history()[2].gain, 0.5);  // halved after the first roll-back
  EXPECT_EQ(session.state().best_index, 0);
  EXPECT_NEAR(session.best_error_percent(), session.history()[0].worst_percent, 1e-12);
  EXPECT_NE(session.message().find("best drive kept (iteration 0"), std::string::npos)
      << session.message();
}

// A drive the plant refused (played nothing): the session ends refused at that iteration with
// the best drive as it was, no record added, and the state saved says so.
TEST(MultiChannelSession, APendingDriveThePlantRefusedEndsItRefusedKeepingTheBest) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  MultiChannelSession session(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                              Options(0.0, 10), InverseOf(plant, TwentyPercentWrong(2)));
  for (int k = 0; k < 2; ++k) {
    const Eigen::MatrixXd u = session.pending().drive_m;
    session.SubmitResponse(plant.Play(u, static_cast<std::uint64_t>(k) + 1));
  }
  ASSERT_FALSE(session.done()) << History(session);
  const Eigen::MatrixXd best = session.best_drive();
  const int best_index = session.state().best_index;
  session.RefusePending("drive refused: drive1: velocity");
  EXPECT_EQ(session.status(), SessionStatus::kRefused);
  const std::string expected =
      "iteration 2: drive refused: drive1: velocity; best drive kept (iteration " +
      std::to_string(best_index);
  EXPECT_EQ(session.message().rfind(expected, 0), 0u) << session.message();
  EXPECT_EQ(session.history().size(), 2u);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.best_drive(), best, 1e-15));
  EXPECT_EQ(DeserializeMultiChannelState(SerializeMultiChannelState(session.state())).status,
            SessionStatus::kRefused);
  EXPECT_THROW(session.RefusePending("again"), std::logic_error);
  EXPECT_THROW(session.pending(), std::logic_error);
}

// A drive computed outside the session (the campaign's solve on a vehicle model): offered through
// the same safety pass with the pending index and gain (here a drive 10x the stroke: clipped and
// named), decided on as the session's own (a worse replay rolled back, the best kept); a drive
// of the wrong shape or with NaN is refused, and nothing can be offered once done.
TEST(MultiChannelSession, ADriveOfferedFromOutsideIsMadeSafeAndDecidedOn) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  MultiChannelSession session(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                              Options(0.0, 2), InverseOf(plant));
  const Eigen::MatrixXd u0 = session.pending().drive_m;
  const MultiChannelRecord first = session.SubmitResponse(plant.Play(u0, 1));
  const int index = session.pending().index;
  const double gain = session.pending().gain;
  const double stroke = plant.drives()[0].limits.stroke_m;
  Eigen::MatrixXd far = session.best_drive();
  far.col(0) *= 10.0 * stroke / far.col(0).cwiseAbs().maxCoeff();
  session.OfferDrive(far);
  EXPECT_EQ(session.pending().index, index);
  EXPECT_EQ(session.pending().gain, gain);
  EXPECT_TRUE(session.pending().clipped);
  EXPECT_NE(session.pending().note.find("drive channel '" + plant.drives()[0].name + "'"),
            std::string::npos)
      << session.pending().note;
  EXPECT_LE(session.pending().drive_m.col(0).cwiseAbs().maxCoeff(), stroke);
  const MultiChannelRecord worse = session.SubmitResponse(plant.Play(session.pending().drive_m, 2));
  EXPECT_TRUE(worse.rolled_back);
  EXPECT_GT(worse.worst_percent, first.worst_percent);
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.best_drive(), u0, 0.0));
  EXPECT_THROW(session.OfferDrive(Eigen::MatrixXd::Zero(3, 2)), std::invalid_argument);
  Eigen::MatrixXd nan = u0;
  nan(5, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(session.OfferDrive(nan), std::invalid_argument);
  session.OfferDrive(u0);  // the best drive again: its replay ends the budget
  session.SubmitResponse(plant.Play(session.pending().drive_m, 3));
  ASSERT_TRUE(session.done()) << session.message();
  EXPECT_THROW(session.OfferDrive(u0), std::logic_error);
}

// Issue 17 (review), finding 2: with safety.policy refuse, the session's own candidate (computed
// from a model of a fifth of the plant's gain: five times the drive it needs, beyond the stroke)
// ended a session whose drives are all replaced from outside (the campaign's solve on a vehicle
// model), though it is never played. With OwnDrives::kReplaced it ends nothing: the pending drive
// is rest, the refusal in its note, until a drive is offered; a drive offered that the pass
// refuses, which would be played, still ends the session refused.
TEST(MultiChannelSession, ACandidateThatIsReplacedIsNeverRefused) {
  // The exact drives peak at 10 mm and 0.3 m/s; five times that is beyond these limits.
  core::RigLimits limits;
  limits.stroke_m = 0.02;
  limits.velocity_m_s = 0.6;
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise, limits);
  MultiChannelOptions options = Options(0.0, 3);
  options.safety.policy = SafetyPolicy::kRefuse;
  const Eigen::MatrixXd reference = ReferenceOf(plant, 3);
  const auto weak = InverseOf(plant, Eigen::MatrixXd::Constant(2, 2, 0.2));
  // As it was, and as a session whose drives are played still is: refused at u_0.
  MultiChannelSession played(reference, kFs, plant.drives(), plant.responses(), options, weak);
  ASSERT_EQ(played.status(), SessionStatus::kRefused) << played.message();
  MultiChannelSession session(reference, kFs, plant.drives(), plant.responses(), options, weak,
                              OwnDrives::kReplaced);
  ASSERT_FALSE(session.done()) << session.message();
  EXPECT_EQ(session.pending().drive_m.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NE(session.pending().note.find("the session's own candidate, to be replaced"),
            std::string::npos)
      << session.pending().note;
  // The drive that is played: the exact model's u_0, within the limits.
  const MultiChannelSession exact(reference, kFs, plant.drives(), plant.responses(), options,
                                  InverseOf(plant));
  ASSERT_FALSE(exact.done()) << exact.message();
  session.OfferDrive(exact.pending().drive_m);
  // Through the safety pass again (its taper once more): the same drive to 1 nm.
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.pending().drive_m, exact.pending().drive_m, 1e-9));
  session.SubmitResponse(plant.Play(session.pending().drive_m, 1));
  // The next candidate is five times the correction again: not refused, to be replaced.
  ASSERT_FALSE(session.done()) << session.message();
  EXPECT_EQ(session.pending().index, 1);
  // Saved and resumed in that state (a stop before the drive was offered), it stays so.
  const MultiChannelSession resumed = MultiChannelSession::Resume(
      DeserializeMultiChannelState(SerializeMultiChannelState(session.state())), weak,
      OwnDrives::kReplaced);
  EXPECT_FALSE(resumed.done());
  // A drive offered beyond the stroke under refuse would be played: it ends the session.
  Eigen::MatrixXd far = session.best_drive();
  far.col(0) *= 10.0 * plant.drives()[0].limits.stroke_m / far.col(0).cwiseAbs().maxCoeff();
  session.OfferDrive(far);
  EXPECT_EQ(session.status(), SessionStatus::kRefused);
  EXPECT_NE(session.message().find("iteration 1: drive channel '" + plant.drives()[0].name + "'"),
            std::string::npos)
      << session.message();
}

// A model update after iteration 0 (the campaign's model around the trajectory): the pending
// correction is recomputed from the best iteration with the new inverse, the same drive a session
// built on that inverse offers from the same best drive and error; a misfit inverse is refused.
TEST(MultiChannelSession, AReplacedInverseRecomputesThePendingCorrection) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  const auto exact = InverseOf(plant);
  MultiChannelSession session(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                              Options(0.0, 4), InverseOf(plant, TwentyPercentWrong(2)));
  const Eigen::MatrixXd u0 = session.pending().drive_m;
  session.ReplaceInverse(exact);  // nothing measured yet: u_0 stays
  EXPECT_TRUE(rigloop::testing::AllNearAbs(session.pending().drive_m, u0, 0.0));
  session.ReplaceInverse(InverseOf(plant, TwentyPercentWrong(2)));
  session.SubmitResponse(plant.Play(u0, 1));
  const Eigen::MatrixXd wrong_step = session.pending().drive_m;
  MultiChannelSession wrong(ReferenceOf(plant, 3), kFs, plant.drives(), plant.responses(),
                            Options(0.0, 4), InverseOf(plant, TwentyPercentWrong(2)));
  wrong.SubmitResponse(plant.Play(wrong.pending().drive_m, 1));
  EXPECT_TRUE(rigloop::testing::AllNearAbs(wrong_step, wrong.pending().drive_m, 1e-15));
  session.ReplaceInverse(exact);
  // By hand: Q[u_b + gamma L T(e_b)] with the exact inverse, then the safety pass (not binding).
  Eigen::MatrixXd error = session.state().best_error;
  const Eigen::Index taper = TaperSamples(Options(0.0, 4).safety.taper_s, kFs);
  for (Eigen::Index c = 0; c < 2; ++c) ApplyCosineTaper(error.col(c), taper);
  Eigen::MatrixXd expected = exact->Update(session.best_drive(), error, 1.0);
  for (Eigen::Index c = 0; c < 2; ++c) ApplyCosineTaper(expected.col(c), taper);  // the offer's
  EXPECT_FALSE(session.pending().clipped);
  EXPECT_EQ(session.pending().index, 1);
  EXPECT_GT((session.pending().drive_m - wrong_step).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT((session.pending().drive_m - expected).cwiseAbs().maxCoeff(), 1e-9);
  // The exact inverse's step ends far better than the wrong one's.
  const MultiChannelRecord next = session.SubmitResponse(plant.Play(session.pending().drive_m, 2));
  const MultiChannelRecord next_wrong =
      wrong.SubmitResponse(plant.Play(wrong.pending().drive_m, 2));
  EXPECT_LT(next.worst_percent, 0.5 * next_wrong.worst_percent);
  // Other channel counts or record lengths are refused.
  FakeMultiChannelPlant four = MakeFourPosterPlant(kFs, kNoise);
  try {
    session.ReplaceInverse(InverseOf(four));
    ADD_FAILURE() << "a 4 x 4 inverse replaced a 2 x 2 one";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the inverse is for 4 drive and 4 controlled channels"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(session.ReplaceInverse(nullptr), std::invalid_argument);
  session.RefusePending("stop");
  EXPECT_THROW(session.ReplaceInverse(exact), std::logic_error);
}

TEST(MultiChannelSession, ResumedFromItsSavedStateEndsAsUninterrupted) {
  FakeMultiChannelPlant plant = MakeFourPosterPlant(kFs, kNoise);
  const Eigen::MatrixXd reference = ReferenceOf(plant, 9);
  const auto inverse = InverseOf(plant, TwentyPercentWrong(4));
  // The high band's step gain on (every option of the state in play).
  MultiChannelOptions options = Options(0.05, 8);
  options.learning.step_gain_high = 0.5;
  options.learning.step_gain_high_hz = 40.0;
  MultiChannelSession whole(reference, kFs, plant.drives(), plant.responses(), options, inverse);
  PlayToTheEnd(whole, plant);

  MultiChannelSession first(reference, kFs, plant.drives(), plant.responses(), options, inverse);
  for (int i = 0; i < 2; ++i) {
    first.SubmitResponse(
        plant.Play(first.pending().drive_m, static_cast<std::uint64_t>(first.pending().index) + 1));
  }
  const std::string text = SerializeMultiChannelState(first.state());
  EXPECT_EQ(text.rfind("schema rigloop.multi_channel_session/6\n", 0), 0u);
  MultiChannelSession resumed =
      MultiChannelSession::Resume(DeserializeMultiChannelState(text), inverse);
  EXPECT_LE((resumed.pending().drive_m - first.pending().drive_m).cwiseAbs().maxCoeff(), 0.0);
  PlayToTheEnd(resumed, plant);
  ASSERT_EQ(resumed.history().size(), whole.history().size()) << History(resumed) << "\n"
                                                              << History(whole);
  for (std::size_t i = 0; i < whole.history().size(); ++i) {
    for (std::size_t c = 0; c < 4; ++c) {
      // 17 significant digits read back as the same doubles: the same drives, the same errors.
      EXPECT_DOUBLE_EQ(resumed.history()[i].metrics.rel_rms_error_percent[c],
                       whole.history()[i].metrics.rel_rms_error_percent[c]);
    }
  }
  EXPECT_EQ(resumed.status(), whole.status());
  EXPECT_LE((resumed.best_drive() - whole.best_drive()).cwiseAbs().maxCoeff(), 0.0);
  // A damaged state names its field; another inverse is refused.
  std::string damaged = text;
  damaged.replace(damaged.find("options.gain "), 13, "options.gian ");
  try {
    DeserializeMultiChannelState(damaged);
    FAIL() << "damaged state accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("field 'options.gain'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DeserializeMultiChannelState("schema rigloop.correction_session/2\n"),
               std::invalid_argument);
  // A /1 state (before learning) is refused, not read with learning made up.
  const std::string schema6 = "schema rigloop.multi_channel_session/6";
  const std::string schema5 = "schema rigloop.multi_channel_session/5";
  const std::string schema4 = "schema rigloop.multi_channel_session/4";
  std::string old = text;
  old.replace(0, schema5.size(), "schema rigloop.multi_channel_session/1");
  EXPECT_THROW(DeserializeMultiChannelState(old), std::invalid_argument);
  const auto erase = [](std::string t, const std::vector<std::string>& keys, bool cut_yy = true) {
    // learned.yy (/4 on), the last entry, spans its values' lines: cut there.
    const std::size_t yy = t.find("\nlearned.yy ");
    EXPECT_NE(yy, std::string::npos);
    if (cut_yy && yy != std::string::npos) t.erase(yy + 1);
    for (const std::string& key : keys) {
      const std::size_t at = t.find("\n" + key);
      EXPECT_NE(at, std::string::npos) << key;
      if (at != std::string::npos) t.erase(at + 1, t.find('\n', at + 1) - at);
    }
    return t;
  };
  const std::vector<std::string> high_keys = {"options.learning.step_gain_high ",
                                              "options.learning.step_gain_high_hz "};
  // A /5 state (before the high band's step gain) is read as it behaved, with
  // step_gain_high_hz 0 (off): the same state as the /6 one of that; /6 without the two keys is
  // refused.
  MultiChannelSessionState low_only = first.state();
  low_only.options.learning.step_gain_high = 1.0;
  low_only.options.learning.step_gain_high_hz = 0.0;
  const std::string text_low_only = SerializeMultiChannelState(low_only);
  std::string v5 = erase(text_low_only, high_keys, false);
  v5.replace(0, schema6.size(), schema5);
  const MultiChannelSessionState read5 = DeserializeMultiChannelState(v5);
  EXPECT_EQ(read5.options.learning.step_gain_high_hz, 0.0);
  EXPECT_EQ(read5.options.learning.step_gain_high, 1.0);
  EXPECT_EQ(SerializeMultiChannelState(read5), text_low_only);
  std::string v5as6 = v5;
  v5as6.replace(0, schema5.size(), schema6);
  EXPECT_THROW(DeserializeMultiChannelState(v5as6), std::invalid_argument);
  std::vector<std::string> gain_keys = {"options.learning.step_gain_low ",
                                        "options.learning.step_gain_low_hz "};
  gain_keys.insert(gain_keys.end(), high_keys.begin(), high_keys.end());
  // A /4 state (before the ride band's step gain) is read as it behaved, with step_gain_low_hz
  // 0 (off): the same state as the /6 one of that; /5 without the two keys is refused.
  MultiChannelSessionState flat = low_only;
  flat.options.learning.step_gain_low = 1.0;
  flat.options.learning.step_gain_low_hz = 0.0;
  const std::string text_flat = SerializeMultiChannelState(flat);
  std::string v4 = erase(text_flat, gain_keys, false);
  v4.replace(0, schema5.size(), schema4);
  const MultiChannelSessionState read4 = DeserializeMultiChannelState(v4);
  EXPECT_EQ(read4.options.learning.step_gain_low_hz, 0.0);
  EXPECT_EQ(SerializeMultiChannelState(read4), text_flat);
  std::string v4as5 = erase(text_flat, high_keys, false);
  v4as5.replace(0, schema6.size(), schema5);
  v4as5 = erase(v4as5, {"options.learning.step_gain_low ", "options.learning.step_gain_low_hz "},
                false);
  EXPECT_THROW(DeserializeMultiChannelState(v4as5), std::invalid_argument);
  const std::vector<std::string> prior_keys = {
      "options.learning.prior ", "options.learning.prior_std_min ", "options.learning.noise ",
      "options.learning.step_gain_low ", "options.learning.step_gain_low_hz ",
      "options.learning.step_gain_high ", "options.learning.step_gain_high_hz "};
  // A /3 state (before the measured prior and the residual noise) is read as it behaved, with the
  // uniform prior, prior_std_min 0.1, the transducer noise and no summed response power: the
  // same state as the /6 one of those; /4 without them is refused.
  MultiChannelSessionState uniform = flat;
  uniform.options.learning.prior = MatrixLearningPrior::kUniform;
  uniform.options.learning.prior_std_min = 0.1;
  uniform.options.learning.noise = MatrixLearningNoise::kTransducer;
  uniform.learned.yy.resize(0, 0);
  const std::string text_uniform = SerializeMultiChannelState(uniform);
  std::string v3 = erase(text_uniform, prior_keys);
  v3.replace(0, schema5.size(), "schema rigloop.multi_channel_session/3");
  const MultiChannelSessionState read3 = DeserializeMultiChannelState(v3);
  EXPECT_EQ(read3.options.learning.prior, MatrixLearningPrior::kUniform);
  EXPECT_EQ(SerializeMultiChannelState(read3), text_uniform);
  std::string v3as4 = v3;
  v3as4.replace(0, std::string("schema rigloop.multi_channel_session/3").size(), schema4);
  EXPECT_THROW(DeserializeMultiChannelState(v3as4), std::invalid_argument);
  // A /2 state (before the origin pair) is read as it behaved, with origin none: the same state
  // as the /6 one of origin none; /3 without the origin fields is refused.
  MultiChannelSessionState none = uniform;
  none.options.learning.origin = MatrixLearningOrigin::kNone;
  const std::string text_none = SerializeMultiChannelState(none);
  std::string v2 = erase(text_none, {"options.learning.origin ", "options.learning.origin_step_gain ",
                                     "options.learning.origin_error_limit_percent ",
                                     "options.learning.prior ", "options.learning.prior_std_min ",
                                     "options.learning.noise ", "options.learning.step_gain_low ",
                                     "options.learning.step_gain_low_hz ",
                                     "options.learning.step_gain_high ",
                                     "options.learning.step_gain_high_hz "});
  v2.replace(0, schema5.size(), "schema rigloop.multi_channel_session/2");
  const MultiChannelSessionState read2 = DeserializeMultiChannelState(v2);
  EXPECT_EQ(read2.options.learning.origin, MatrixLearningOrigin::kNone);
  EXPECT_EQ(SerializeMultiChannelState(read2), text_none);
  std::string v2as3 = v2;
  v2as3.replace(0, std::string("schema rigloop.multi_channel_session/2").size(),
                "schema rigloop.multi_channel_session/3");
  EXPECT_THROW(DeserializeMultiChannelState(v2as3), std::invalid_argument);
  FakeMultiChannelPlant two = MakeTwoPostPlant(kFs, 0.3, kNoise);
  EXPECT_THROW(MultiChannelSession::Resume(DeserializeMultiChannelState(text), InverseOf(two)),
               std::invalid_argument);
}

std::string Refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(MultiChannelSession, RefusesBadInputWithALineNamingTheChannel) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  const Eigen::MatrixXd reference = ReferenceOf(plant, 3);
  const auto inverse = InverseOf(plant);
  const std::vector<std::string> names = {"front.acceleration", "rear.acceleration"};
  const auto start = [&](const Eigen::MatrixXd& r, double fs,
                         std::vector<DriveChannelLimits> drives,
                         std::vector<std::string> controlled) {
    return Refusal(
        [&] { MultiChannelSession(r, fs, drives, controlled, Options(0.1, 3), inverse); });
  };
  // Wrong column count.
  Eigen::MatrixXd three(reference.rows(), 3);
  three << reference, reference.col(0);
  EXPECT_NE(start(three, kFs, plant.drives(), names)
                .find("has 3 columns, expected 2 (front.acceleration, rear.acceleration)"),
            std::string::npos)
      << start(three, kFs, plant.drives(), names);
  // NaN in a channel.
  Eigen::MatrixXd nan = reference;
  nan(4000, 1) = std::nan("");
  EXPECT_NE(start(nan, kFs, plant.drives(), names)
                .find("channel 'rear.acceleration' holds NaN or inf at sample 4000"),
            std::string::npos)
      << start(nan, kFs, plant.drives(), names);
  // A channel that is zero over the evaluation window.
  Eigen::MatrixXd zero = reference;
  zero.col(0).setZero();
  EXPECT_NE(start(zero, kFs, plant.drives(), names).find("channel 'front.acceleration' is zero"),
            std::string::npos);
  // Mismatched rates.
  EXPECT_NE(start(reference, 500.0, plant.drives(), names)
                .find("reference is at 500 Hz, the inverse was built for 512 Hz"),
            std::string::npos)
      << start(reference, 500.0, plant.drives(), names);
  // A drive channel's limits.
  std::vector<DriveChannelLimits> bad = plant.drives();
  bad[1].limits.velocity_m_s = 0.0;
  EXPECT_NE(start(reference, kFs, bad, names).find("drive channel 'drive1': limits"),
            std::string::npos)
      << start(reference, kFs, bad, names);
  // An inverse for other channel counts.
  std::vector<DriveChannelLimits> one = {plant.drives()[0]};
  EXPECT_NE(start(reference, kFs, one, names)
                .find("the inverse is for 2 drive and 2 controlled channels"),
            std::string::npos)
      << start(reference, kFs, one, names);

  // Responses: wrong columns, wrong length, NaN; the session is unchanged after each refusal.
  MultiChannelSession session(reference, kFs, plant.drives(), names, Options(0.1, 3), inverse);
  const Eigen::MatrixXd pending = session.pending().drive_m;
  const Eigen::MatrixXd y = plant.Play(pending, 1);
  EXPECT_NE(
      Refusal([&] {
        session.SubmitResponse(y.leftCols(1));
      }).find("the response has 1 columns, expected 2 (front.acceleration, rear.acceleration)"),
      std::string::npos);
  EXPECT_NE(Refusal([&] { session.SubmitResponse(y.topRows(100)); }).find("100 samples"),
            std::string::npos);
  Eigen::MatrixXd y_nan = y;
  y_nan(10, 0) = std::numeric_limits<double>::infinity();
  EXPECT_NE(Refusal([&] {
              session.SubmitResponse(y_nan);
            }).find("channel 'front.acceleration' holds NaN or inf at sample 10"),
            std::string::npos);
  EXPECT_TRUE(session.history().empty());
  EXPECT_LE((session.pending().drive_m - pending).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NO_THROW(session.SubmitResponse(y));
  // initial_drive reference needs as many drives as controlled channels: fine here (2 and 2).
  MultiChannelOptions by_reference = Options(0.1, 3);
  by_reference.initial_drive = InitialDrive::kReference;
  EXPECT_NO_THROW(
      MultiChannelSession(reference, kFs, plant.drives(), names, by_reference, inverse));
  MultiChannelOptions bad_gain = Options(0.1, 3);
  bad_gain.gain = 2.5;
  EXPECT_NE(Refusal([&] {
              MultiChannelSession(reference, kFs, plant.drives(), names, bad_gain, inverse);
            }).find("gain must lie in (0, 2)"),
            std::string::npos);
}

}  // namespace
}  // namespace rigloop::correction
