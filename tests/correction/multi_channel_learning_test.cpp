// Tests of correction/multi_channel_learning (G learned from the replays' steps) on the coupled
// linear fake plants (tests/support/fake_multi_channel_plant.hpp): the 1 x 1 case is the
// single-channel secant (trajectory_learning.hpp), the diagonal inverse learns each channel
// from its own drive and response alone, steps with energy move a wrong model to the plant's G,
// steps without energy leave the prior, bad input is refused; and in the session:
// learning corrects a wrong model's overshoot, and a resumed session learns as the uninterrupted
// one, to the bit.
#include "correction/multi_channel_learning.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "correction/drive_safety.hpp"
#include "correction/inverse.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "correction/multi_channel_session.hpp"
#include "correction/trajectory_learning.hpp"
#include "tests/support/fake_multi_channel_plant.hpp"
#include "tests/support/road_drives.hpp"

namespace rigloop::correction {
namespace {

using rigloop::testing::FakeMultiChannelPlant;
using rigloop::testing::MakeFourPosterPlant;
using rigloop::testing::MakeTwoPostPlant;

constexpr double kFs = 512.0;
constexpr double kDuration = 16.0;
constexpr double kNoise = 1e-6;  // 1 um on responses of mm

Eigen::Index Samples() { return static_cast<Eigen::Index>(kDuration * kFs); }

// Road-like drives, one seed per channel, at rest 1.5 s at each end (as the session test's).
Eigen::MatrixXd RoadDrives(Eigen::Index channels, std::uint64_t seed, double peak_m) {
  return testing::RoadDrives(channels, kFs,
                             {.duration_s = kDuration, .first_seed = seed, .seed_step = 1,
                              .peak_displacement_m = peak_m, .peak_velocity_m_s = 30.0 * peak_m});
}

InverseOptions Band() {
  InverseOptions o;
  o.band_high_hz = 40.0;
  o.transition_hz = 20.0;
  return o;
}

std::shared_ptr<const MultiChannelInverse> InverseOf(const FakeMultiChannelPlant& plant,
                                                     const Eigen::MatrixXd& factor = {}) {
  return std::make_shared<const MultiChannelInverse>(MultiChannelInverse::Build(
      [&](const Eigen::VectorXd& w) { return plant.Response(w, factor); }, Samples(), kFs,
      Band()));
}

Eigen::MatrixXd TwentyPercentWrong(Eigen::Index n) {
  Eigen::MatrixXd f(n, n);
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::Index c = 0; c < n; ++c) f(r, c) = (r + 2 * c) % 3 == 0 ? 1.2 : 0.8;
  }
  return f;
}

MatrixLearningOptions Learning(MatrixLearningMode mode) {
  MatrixLearningOptions o;
  o.mode = mode;
  return o;
}

// sqrt(sum over the bins in [lo, hi) Hz of ||G_a - G_b||_F^2 / sum of ||G_b||_F^2).
double RelativeDistance(const std::vector<Eigen::MatrixXcd>& a,
                        const std::vector<Eigen::MatrixXcd>& b, const Eigen::VectorXd& f, double lo,
                        double hi) {
  double num = 0.0;
  double den = 0.0;
  for (Eigen::Index k = 0; k < f.size(); ++k) {
    if (f[k] < lo || f[k] >= hi) continue;
    const auto i = static_cast<std::size_t>(k);
    num += (a[i] - b[i]).squaredNorm();
    den += b[i].squaredNorm();
  }
  return std::sqrt(num / den);
}

TEST(MultiChannelLearning, TheOneByOneLeastSquaresIsTheSingleChannelSecant) {
  FakeMultiChannelPlant two = MakeTwoPostPlant(kFs, 0.0, kNoise);
  const Eigen::MatrixXd wrong = 1.3 * Eigen::MatrixXd::Ones(2, 2);
  // Channel 0 of the uncoupled plant as a 1 x 1 model, 30 % too large.
  const auto g11 = [&](const Eigen::VectorXd& w) {
    std::vector<Eigen::MatrixXcd> g = two.Response(w, wrong);
    for (Eigen::MatrixXcd& gk : g) gk = gk.topLeftCorner(1, 1).eval();
    return g;
  };
  const MultiChannelInverse matrix = MultiChannelInverse::Build(g11, Samples(), kFs, Band());
  const FrequencyDomainInverse single = FrequencyDomainInverse::Build(
      [&](const Eigen::VectorXd& w) {
        const std::vector<Eigen::MatrixXcd> g = g11(w);
        Eigen::VectorXcd v(w.size());
        for (Eigen::Index k = 0; k < w.size(); ++k) v[k] = g[static_cast<std::size_t>(k)](0, 0);
        return v;
      },
      Samples(), kFs, Band());
  LearningOptions one;  // the single-channel defaults: forgetting 0.3, h 8, prior_std 0.5
  MatrixLearningOptions many = Learning(MatrixLearningMode::kLeastSquares);
  many.forgetting = one.forgetting;
  many.smoothing_bins = one.smoothing_bins;
  many.prior_std = one.prior_std;
  SecantSums s1;
  MatrixSecantSums sm;
  for (std::uint64_t j = 1; j <= 3; ++j) {
    const Eigen::MatrixXd du = RoadDrives(2, 10 * j, 0.002);
    const Eigen::MatrixXd dy = two.Play(du, j);
    AddSecantPair(single, one, du.col(0), dy.col(0), &s1);
    AddMatrixSecantPair(matrix, many, du.leftCols(1), dy.leftCols(1), &sm);
  }
  const Eigen::VectorXcd expected = LearnedResponse(single, one, s1);
  const std::vector<Eigen::MatrixXcd> learned = LearnedMatrixResponse(matrix, many, sm);
  const Eigen::VectorXd& band = matrix.active_band();
  double worst = 0.0;
  Eigen::Index compared = 0;
  for (Eigen::Index k = 0; k < band.size(); ++k) {
    if (band[k] == 0) continue;  // outside the band the matrix form keeps the prior (L = 0)
    worst = std::max(worst, std::abs(learned[static_cast<std::size_t>(k)](0, 0) - expected[k]) /
                                std::abs(expected[k]));
    ++compared;
  }
  EXPECT_GT(compared, 1000);
  EXPECT_LT(worst, 1e-10);
}

// coupling: diagonal ignores the coupling in the learning as in the inverse (the comparison issue
// 16 asks for: each channel corrected alone). On the 2 x 2 plant with coupling 0.6 and a model
// 20 % wrong, three road steps on both drives at once: the learned G_ii is the 1 x 1 estimate of
// channel i alone (its model G_ii, drive i's steps, response i's), the off-diagonal entries stay
// the model's; with the full inverse the same pairs move the off-diagonal entries too.
TEST(MultiChannelLearning, TheDiagonalInverseLearnsEachChannelFromItsOwnDriveAndResponse) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const Eigen::MatrixXd factor = TwentyPercentWrong(2);
  const auto model = [&](const Eigen::VectorXd& w) { return plant.Response(w, factor); };
  const MultiChannelInverse diagonal =
      MultiChannelInverse::Build(model, Samples(), kFs, Band(), CouplingMode::kDiagonal);
  const MultiChannelInverse full = MultiChannelInverse::Build(model, Samples(), kFs, Band());
  const MatrixLearningOptions options = Learning(MatrixLearningMode::kLeastSquares);
  std::vector<MatrixSecantSums> alone(2);
  std::vector<MultiChannelInverse> single;
  for (Eigen::Index i = 0; i < 2; ++i) {
    single.push_back(MultiChannelInverse::Build(
        [&, i](const Eigen::VectorXd& w) {
          std::vector<Eigen::MatrixXcd> g = model(w);
          for (Eigen::MatrixXcd& gk : g) gk = gk.block(i, i, 1, 1).eval();
          return g;
        },
        Samples(), kFs, Band()));
  }
  MatrixSecantSums sums_diagonal;
  MatrixSecantSums sums_full;
  for (std::uint64_t j = 1; j <= 3; ++j) {
    const Eigen::MatrixXd du = RoadDrives(2, 10 * j, 0.005);
    const Eigen::MatrixXd dy = plant.Play(du, j);
    AddMatrixSecantPair(diagonal, options, du, dy, &sums_diagonal);
    AddMatrixSecantPair(full, options, du, dy, &sums_full);
    for (Eigen::Index i = 0; i < 2; ++i) {
      AddMatrixSecantPair(single[static_cast<std::size_t>(i)], options, du.col(i), dy.col(i),
                          &alone[static_cast<std::size_t>(i)]);
    }
  }
  const std::vector<Eigen::MatrixXcd> g = LearnedMatrixResponse(diagonal, options, sums_diagonal);
  const std::vector<Eigen::MatrixXcd> g_full = LearnedMatrixResponse(full, options, sums_full);
  const std::vector<Eigen::MatrixXcd> prior = diagonal.ModelResponse();
  std::vector<std::vector<Eigen::MatrixXcd>> g_alone;
  for (Eigen::Index i = 0; i < 2; ++i) {
    g_alone.push_back(LearnedMatrixResponse(single[static_cast<std::size_t>(i)], options,
                                            alone[static_cast<std::size_t>(i)]));
  }
  const Eigen::VectorXd& band = diagonal.active_band();
  double worst_diagonal = 0.0;
  double worst_off = 0.0;
  double moved_full = 0.0;
  double moved_diagonal = 0.0;
  for (Eigen::Index k = 0; k < band.size(); ++k) {
    if (band[k] == 0) continue;
    const auto b = static_cast<std::size_t>(k);
    for (Eigen::Index i = 0; i < 2; ++i) {
      const std::complex<double> expected = g_alone[static_cast<std::size_t>(i)][b](0, 0);
      worst_diagonal =
          std::max(worst_diagonal, std::abs(g[b](i, i) - expected) / std::abs(expected));
      moved_diagonal = std::max(moved_diagonal, std::abs(g[b](i, i) - prior[b](i, i)) /
                                                    std::abs(prior[b](i, i)));
      const Eigen::Index j = 1 - i;
      worst_off = std::max(worst_off, std::abs(g[b](i, j) - prior[b](i, j)) /
                                          std::abs(prior[b](i, j)));
      moved_full = std::max(moved_full, std::abs(g_full[b](i, j) - prior[b](i, j)) /
                                            std::abs(prior[b](i, j)));
    }
  }
  EXPECT_LT(worst_diagonal, 1e-10);  // channel i's own 1 x 1 estimate
  EXPECT_LT(worst_off, 1e-14);       // the off-diagonal entries are the model's, untouched
  EXPECT_GT(moved_diagonal, 0.1);    // the steps did move G_ii (the test can fail)
  EXPECT_GT(moved_full, 0.1);        // and the full estimate moves the coupling terms
}

// The 2 x 2 plant with coupling 0.6, the model 20 % wrong in every entry; three steps of road
// drives (5 mm, 1000 times the noise). Where the road's steps carry energy (1-8 Hz: the road's
// band, where it has most of its power), the learned G is 5-7 times closer to the plant than the
// model.
TEST(MultiChannelLearning, StepsWithEnergyMoveAWrongModelToThePlant) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  const std::vector<Eigen::MatrixXcd> truth = plant.Response(model->grid().omega);
  const Eigen::VectorXd f = model->grid().FrequenciesHz(kFs);
  const double before = RelativeDistance(model->ModelResponse(), truth, f, 1.0, 8.0);
  EXPECT_GT(before, 0.15);
  for (MatrixLearningMode mode : {MatrixLearningMode::kLeastSquares, MatrixLearningMode::kBroyden}) {
    SCOPED_TRACE(ToString(mode));
    const MatrixLearningOptions options = Learning(mode);
    MatrixSecantSums sums;
    std::vector<double> after;
    for (std::uint64_t j = 1; j <= 3; ++j) {
      const Eigen::MatrixXd du = RoadDrives(2, 10 * j, 0.005);
      AddMatrixSecantPair(*model, options, du, plant.Play(du, j), &sums);
      after.push_back(
          RelativeDistance(LearnedMatrixResponse(*model, options, sums), truth, f, 1.0, 8.0));
    }
    EXPECT_EQ(sums.pairs, 3);
    // Measured (model 0.200, h 4): least_squares 0.0435, 0.0309, 0.0268; broyden 0.0435,
    // 0.0475, 0.0398 (each step moves the previous estimate, and its own rank-limited window is
    // all it knows of the step: the pooled sums of every pair do better).
    const double ratio = mode == MatrixLearningMode::kLeastSquares ? 0.2 : 0.3;
    EXPECT_LT(after.back(), ratio * before) << after[0] << " " << after[1] << " " << after[2];
    std::cout << "[learning " << ToString(mode) << "] distance to the plant's G: model " << before
              << ", after each pair " << after[0] << " " << after[1] << " " << after[2] << "\n";
  }
}

TEST(MultiChannelLearning, StepsWithoutEnergyLeaveThePrior) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  const Eigen::MatrixXd du = Eigen::MatrixXd::Zero(Samples(), 2);
  for (MatrixLearningMode mode : {MatrixLearningMode::kLeastSquares, MatrixLearningMode::kBroyden}) {
    const MatrixLearningOptions options = Learning(mode);
    MatrixSecantSums sums;
    AddMatrixSecantPair(*model, options, du, plant.Play(du, 1), &sums);
    const std::vector<Eigen::MatrixXcd> g = LearnedMatrixResponse(*model, options, sums);
    const std::vector<Eigen::MatrixXcd> prior = model->ModelResponse();
    double worst = 0.0;
    for (std::size_t k = 0; k < g.size(); ++k)
      worst = std::max(worst, (g[k] - prior[k]).norm() / std::max(prior[k].norm(), 1e-300));
    EXPECT_LT(worst, 1e-12) << ToString(mode);
  }
}

// prior: measured takes the prior's standard deviation per bin and row from the inverse's
// model_distance(): where nothing was measured (-1) it is prior_std (the uniform estimate, to the
// bit); where the model was measured right (distance 0, prior_std_min 1e-6) the estimate stays
// at the model although the steps have energy (with the uniform prior they move it most of the
// way to the plant).
TEST(MultiChannelLearning, TheMeasuredPriorTrustsTheModelWhereItWasMeasured) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  const Eigen::Index bins = model->grid().bins();
  const std::vector<Eigen::MatrixXcd> truth = plant.Response(model->grid().omega);
  const std::vector<Eigen::MatrixXcd> prior = model->ModelResponse();
  const Eigen::VectorXd f = model->grid().FrequenciesHz(kFs);
  MatrixLearningOptions uniform = Learning(MatrixLearningMode::kLeastSquares);
  MatrixLearningOptions measured = uniform;
  measured.prior = MatrixLearningPrior::kMeasured;
  measured.prior_std_min = 1e-6;
  MatrixSecantSums sums;
  for (std::uint64_t j = 1; j <= 2; ++j) {
    const Eigen::MatrixXd du = RoadDrives(2, 10 * j, 0.005);
    AddMatrixSecantPair(*model, uniform, du, plant.Play(du, j), &sums);
  }
  const std::vector<Eigen::MatrixXcd> learned_uniform =
      LearnedMatrixResponse(*model, uniform, sums);
  // Nothing measured: the uniform estimate.
  const MultiChannelInverse unmeasured =
      model->WithModelDistance(Eigen::MatrixXd::Constant(bins, 2, -1.0));
  const std::vector<Eigen::MatrixXcd> same = LearnedMatrixResponse(unmeasured, measured, sums);
  for (std::size_t k = 0; k < same.size(); ++k) {
    ASSERT_EQ((same[k] - learned_uniform[k]).cwiseAbs().maxCoeff(), 0.0) << k;
  }
  // Measured right everywhere: the model stays.
  const MultiChannelInverse right = model->WithModelDistance(Eigen::MatrixXd::Zero(bins, 2));
  const std::vector<Eigen::MatrixXcd> kept = LearnedMatrixResponse(right, measured, sums);
  const double model_error = RelativeDistance(prior, truth, f, 1.0, 8.0);
  const double moved = RelativeDistance(learned_uniform, prior, f, 1.0, 8.0);
  const double stayed = RelativeDistance(kept, prior, f, 1.0, 8.0);
  std::cout << "[measured prior] model " << model_error << " from the plant; uniform moved "
            << moved << ", measured-right moved " << stayed << "\n";
  EXPECT_GT(moved, 0.5 * model_error);
  EXPECT_LT(stayed, 0.01 * model_error);
  // The same with the uniform option: the distance is ignored.
  const std::vector<Eigen::MatrixXcd> ignored = LearnedMatrixResponse(right, uniform, sums);
  for (std::size_t k = 0; k < ignored.size(); ++k) {
    ASSERT_EQ((ignored[k] - learned_uniform[k]).cwiseAbs().maxCoeff(), 0.0) << k;
  }
  EXPECT_THROW(model->WithModelDistance(Eigen::MatrixXd::Zero(bins, 3)), std::invalid_argument);
  MatrixLearningOptions bad = measured;
  bad.prior_std_min = 0.0;
  EXPECT_FALSE(bad.Validate(nullptr));
  EXPECT_EQ(MatrixLearningPriorFromString(ToString(MatrixLearningPrior::kMeasured)),
            MatrixLearningPrior::kMeasured);
  EXPECT_THROW(MatrixLearningPriorFromString("per_bin"), std::invalid_argument);
}

// noise: residual counts what the pooled fit does not explain as noise. On the linear plant
// (what is left is the transducer noise) the estimate is the transducer one's, within a few % of
// the model's error; with a disturbance in the band no drive causes (here 1-8 Hz noise added to
// the responses, invisible above the stop frequency, where the transducer noise is measured) it
// stays nearer the prior than the transducer estimate, which fits the disturbance.
TEST(MultiChannelLearning, TheResidualNoiseTrustsThePriorWhereThePairsDisagree) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  const std::vector<Eigen::MatrixXcd> truth = plant.Response(model->grid().omega);
  const std::vector<Eigen::MatrixXcd> prior = model->ModelResponse();
  const Eigen::VectorXd f = model->grid().FrequenciesHz(kFs);
  MatrixLearningOptions transducer = Learning(MatrixLearningMode::kLeastSquares);
  MatrixLearningOptions residual = transducer;
  residual.noise = MatrixLearningNoise::kResidual;
  const double model_error = RelativeDistance(prior, truth, f, 1.0, 8.0);
  for (const bool disturbed : {false, true}) {
    SCOPED_TRACE(disturbed ? "disturbed" : "linear");
    MatrixSecantSums sums;
    for (std::uint64_t j = 1; j <= 2; ++j) {
      const Eigen::MatrixXd du = RoadDrives(2, 10 * j, 0.005);
      Eigen::MatrixXd dy = plant.Play(du, j);
      // A response no drive explains: another road's drive through the plant, rms about the
      // step's response.
      if (disturbed) dy += plant.Play(RoadDrives(2, 100 * j + 7, 0.005), 50 + j);
      AddMatrixSecantPair(*model, residual, du, dy, &sums);
    }
    const auto by_transducer = LearnedMatrixResponse(*model, transducer, sums);
    const auto by_residual = LearnedMatrixResponse(*model, residual, sums);
    const double t_truth = RelativeDistance(by_transducer, truth, f, 1.0, 8.0);
    const double r_truth = RelativeDistance(by_residual, truth, f, 1.0, 8.0);
    const double t_prior = RelativeDistance(by_transducer, prior, f, 1.0, 8.0);
    const double r_prior = RelativeDistance(by_residual, prior, f, 1.0, 8.0);
    std::cout << "[residual noise, " << (disturbed ? "disturbed" : "linear")
              << "] from the plant: transducer " << t_truth << ", residual " << r_truth
              << "; from the prior: " << t_prior << ", " << r_prior << " (model " << model_error
              << ")\n";
    if (!disturbed) {
      EXPECT_LT(r_truth, 0.3 * model_error);
      EXPECT_NEAR(r_truth, t_truth, 0.05 * model_error);
    } else {
      EXPECT_LT(r_prior, 0.8 * t_prior);
    }
  }
  // The transducer form does not need the summed response power; the residual one refuses sums
  // without it, and the Broyden recursion refuses the residual noise.
  MatrixSecantSums without;
  const Eigen::MatrixXd du = RoadDrives(2, 10, 0.005);
  AddMatrixSecantPair(*model, transducer, du, plant.Play(du, 1), &without);
  without.yy.resize(0, 0);
  EXPECT_NO_THROW(LearnedMatrixResponse(*model, transducer, without));
  EXPECT_THROW(LearnedMatrixResponse(*model, residual, without), std::invalid_argument);
  MatrixLearningOptions broyden = residual;
  broyden.mode = MatrixLearningMode::kBroyden;
  EXPECT_FALSE(broyden.Validate(nullptr));
  EXPECT_EQ(MatrixLearningNoiseFromString(ToString(MatrixLearningNoise::kResidual)),
            MatrixLearningNoise::kResidual);
  EXPECT_THROW(MatrixLearningNoiseFromString("fitted"), std::invalid_argument);
}

TEST(MultiChannelLearning, RefusesBadInput) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const auto model = InverseOf(plant);
  const MatrixLearningOptions options = Learning(MatrixLearningMode::kLeastSquares);
  MatrixSecantSums sums;
  const Eigen::MatrixXd du = RoadDrives(2, 3, 0.005);
  const Eigen::MatrixXd dy = plant.Play(du, 1);
  EXPECT_THROW(AddMatrixSecantPair(*model, options, du.leftCols(1), dy, &sums),
               std::invalid_argument);
  EXPECT_THROW(AddMatrixSecantPair(*model, options, du.topRows(100), dy.topRows(100), &sums),
               std::invalid_argument);
  Eigen::MatrixXd nan = dy;
  nan(5, 1) = std::nan("");
  EXPECT_THROW(AddMatrixSecantPair(*model, options, du, nan, &sums), std::invalid_argument);
  EXPECT_THROW(AddMatrixSecantPair(*model, Learning(MatrixLearningMode::kNone), du, dy, &sums),
               std::invalid_argument);
  EXPECT_TRUE(sums.empty());
  EXPECT_THROW(LearnedMatrixResponse(*model, options, sums), std::invalid_argument);
  // Sums of one mode are not the other's.
  AddMatrixSecantPair(*model, options, du, dy, &sums);
  EXPECT_THROW(LearnedMatrixResponse(*model, Learning(MatrixLearningMode::kBroyden), sums),
               std::invalid_argument);
  EXPECT_EQ(MatrixLearningModeFromString("broyden"), MatrixLearningMode::kBroyden);
  EXPECT_EQ(ToString(MatrixLearningModeFromString("least_squares")), "least_squares");
  try {
    MatrixLearningModeFromString("secant");
    FAIL() << "unknown mode accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("none | broyden | least_squares"), std::string::npos);
  }
  std::string error;
  MatrixLearningOptions bad = options;
  bad.step_gain = 0.0;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.step_gain must lie in (0, 1]");
  bad = options;
  bad.smoothing_bins = -1;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.smoothing_bins must be >= 0");
}

MultiChannelOptions SessionOptions(MatrixLearningMode mode, int max_iterations) {
  MultiChannelOptions o;
  o.tolerance_percent = 0.0;  // run the whole budget
  o.stall_threshold = 0.0;
  o.max_iterations = max_iterations;
  o.learning.mode = mode;
  // A linear plant answers a small step with the gain of a large one: no step_gain to allow for
  // (the default 0.7 is for the road simulators' nonlinear response, docs/correction.md).
  o.learning.step_gain = 1.0;
  // The first correction from the model, whatever iteration 0's error: what these tests compare
  // (the origin pair has its own test).
  o.learning.origin = MatrixLearningOrigin::kNone;
  return o;
}

void PlayToTheEnd(MultiChannelSession& session, FakeMultiChannelPlant& plant) {
  RunMultiChannelSession(session, [&](const MultiChannelPendingDrive& d) {
    return plant.Play(d.drive_m, static_cast<std::uint64_t>(d.index) + 1);
  });
}

// The 4 x 4 plant with a model 20 % wrong in every entry: the corrections computed from the
// learned G end lower than the identified model's in the same budget (measured worst e_rel
// after 3: none 0.730 %, least_squares 0.040 %, broyden 0.045 %).
TEST(MultiChannelLearning, TheSessionCorrectsAWrongModelBetterWithLearning) {
  FakeMultiChannelPlant plant = MakeFourPosterPlant(kFs, kNoise);
  const Eigen::MatrixXd reference = plant.Simulate(RoadDrives(4, 9, 0.01));
  const auto model = InverseOf(plant, TwentyPercentWrong(4));
  std::vector<double> end;
  for (MatrixLearningMode mode : {MatrixLearningMode::kNone, MatrixLearningMode::kLeastSquares,
                                  MatrixLearningMode::kBroyden}) {
    MultiChannelSession session(reference, kFs, plant.drives(), plant.responses(),
                                SessionOptions(mode, 3), model);
    PlayToTheEnd(session, plant);
    end.push_back(session.best_error_percent());
    std::cout << "[learning " << ToString(mode) << "] worst e_rel per iteration:";
    for (const MultiChannelRecord& r : session.history()) std::cout << " " << r.worst_percent;
    std::cout << "\n";
  }
  EXPECT_LT(end[1], 0.2 * end[0]);
  EXPECT_LT(end[2], 0.2 * end[0]);
}

// A model of the wrong sign: without learning the session rolls back twice and ends diverged
// (multi_channel_session_test); with it the rolled-back step is a measurement of the rig like
// any other, and the next correction uses the sign it measured.
TEST(MultiChannelLearning, ARolledBackStepTeachesAWrongSignModelTheRig) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.3, kNoise);
  const Eigen::MatrixXd reference = plant.Simulate(RoadDrives(2, 3, 0.01));
  const auto wrong_sign = InverseOf(plant, -Eigen::MatrixXd::Ones(2, 2));
  for (MatrixLearningMode mode : {MatrixLearningMode::kLeastSquares, MatrixLearningMode::kBroyden}) {
    MultiChannelOptions options = SessionOptions(mode, 5);
    options.tolerance_percent = 0.1;
    MultiChannelSession session(reference, kFs, plant.drives(), plant.responses(), options,
                                wrong_sign);
    PlayToTheEnd(session, plant);
    ASSERT_GE(session.history().size(), 3u) << ToString(mode);
    EXPECT_TRUE(session.history()[1].rolled_back) << ToString(mode);
    // Without learning: diverged after iteration 2 (multi_channel_session_test).
    EXPECT_EQ(session.status(), SessionStatus::kConverged) << ToString(mode) << ": "
                                                           << session.message();
  }
}

// The origin pair (learning.origin always): iteration 0's replay as a step from the rig at rest.
// On a linear plant it is an exact secant along u_0, so the first correction, learned from it,
// is better than the 20 %-wrong model's; the pending drive is the hand-computed one: the pair (u_0,
// y_0 - y_rest) learned, its G's inverse, gamma x origin_step_gain, MakeSafeDrive per channel.
TEST(MultiChannelLearning, TheOriginPairLearnsTheFirstCorrectionFromIterationZero) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const Eigen::MatrixXd reference = plant.Simulate(RoadDrives(2, 7, 0.01));
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  MultiChannelOptions none = SessionOptions(MatrixLearningMode::kLeastSquares, 2);
  MultiChannelOptions origin = none;
  origin.learning.origin = MatrixLearningOrigin::kAlways;
  origin.learning.origin_step_gain = 0.8;
  MultiChannelSession a(reference, kFs, plant.drives(), plant.responses(), none, model);
  MultiChannelSession b(reference, kFs, plant.drives(), plant.responses(), origin, model);
  const Eigen::MatrixXd u0 = b.pending().drive_m;
  ASSERT_LE((u0 - a.pending().drive_m).cwiseAbs().maxCoeff(), 0.0);  // u_0 does not change
  const Eigen::MatrixXd y0 = plant.Play(u0, 1);
  a.SubmitResponse(y0);
  b.SubmitResponse(y0);
  EXPECT_EQ(a.state().learned.pairs, 0);
  ASSERT_EQ(b.state().learned.pairs, 1);
  EXPECT_DOUBLE_EQ(b.pending().gain, 0.8);
  EXPECT_DOUBLE_EQ(a.pending().gain, 1.0);

  const Eigen::Index taper = TaperSamples(origin.safety.taper_s, kFs);
  const Eigen::RowVectorXd rest = y0.topRows(taper / 8).colwise().mean();
  MatrixSecantSums sums;
  AddMatrixSecantPair(*model, origin.learning, u0, y0.rowwise() - rest, &sums);
  const MultiChannelInverse learned =
      model->WithModelResponse(LearnedMatrixResponse(*model, origin.learning, sums));
  Eigen::MatrixXd e0 = reference - y0;
  for (Eigen::Index c = 0; c < e0.cols(); ++c) ApplyCosineTaper(e0.col(c), taper);
  const Eigen::MatrixXd raw = learned.Update(u0, e0, 0.8);
  Eigen::MatrixXd expected(raw.rows(), raw.cols());
  for (Eigen::Index c = 0; c < raw.cols(); ++c) {
    expected.col(c) =
        MakeSafeDrive(raw.col(c), kFs, plant.drives()[static_cast<std::size_t>(c)].limits,
                      origin.safety)
            .drive_m;
  }
  EXPECT_LE((b.pending().drive_m - expected).cwiseAbs().maxCoeff(),
            1e-12 * expected.cwiseAbs().maxCoeff());

  // A static level on every controlled channel (a force channel's load) is the rig at rest, not
  // a step: the same pair is learned.
  {
    const Eigen::RowVectorXd load = Eigen::RowVectorXd::Constant(2, 0.05);  // 50 mm on mm
    MultiChannelSession loaded(reference, kFs, plant.drives(), plant.responses(), origin, model);
    loaded.SubmitResponse(y0.rowwise() + load);
    const MatrixSecantSums& with = loaded.state().learned;
    const MatrixSecantSums& without = b.state().learned;
    ASSERT_EQ(with.pairs, 1);
    EXPECT_LE((with.yu - without.yu).cwiseAbs().maxCoeff(),
              1e-9 * without.yu.cwiseAbs().maxCoeff());
    EXPECT_LE((with.uu - without.uu).cwiseAbs().maxCoeff(), 0.0);
  }
  // auto: the origin pair when iteration 0's worst e_rel exceeds the limit, else the model.
  const double first = a.history().front().worst_percent;
  for (const double limit : {0.5 * first, 2.0 * first}) {
    MultiChannelOptions automatic = origin;
    automatic.learning.origin = MatrixLearningOrigin::kAuto;
    automatic.learning.origin_error_limit_percent = limit;
    MultiChannelSession c(reference, kFs, plant.drives(), plant.responses(), automatic, model);
    c.SubmitResponse(y0);
    const MultiChannelSession& same = limit < first ? b : a;
    EXPECT_EQ(c.state().learned.pairs, same.state().learned.pairs) << limit;
    EXPECT_DOUBLE_EQ(c.pending().gain, limit < first ? 0.8 : 1.0) << limit;
    EXPECT_LE((c.pending().drive_m - same.pending().drive_m).cwiseAbs().maxCoeff(), 0.0) << limit;
  }

  // The first correction with the full origin step (1) against the model's.
  MultiChannelOptions full_step = origin;
  full_step.learning.origin_step_gain = 1.0;
  MultiChannelSession d(reference, kFs, plant.drives(), plant.responses(), full_step, model);
  d.SubmitResponse(y0);
  const MultiChannelRecord ra = a.SubmitResponse(plant.Play(a.pending().drive_m, 2));
  const MultiChannelRecord rd = d.SubmitResponse(plant.Play(d.pending().drive_m, 2));
  std::cout << "[origin] iteration 1 worst e_rel: model " << ra.worst_percent << " %, origin pair "
            << rd.worst_percent << " % (iteration 0 " << first << " %)\n";
  // Measured 4.60 % against 5.57 % (iteration 0 9.53 %): one pair is rank one per bin, pooled
  // over 9 bins of two road drives, so it corrects the model along u_0 and leaves the rest.
  EXPECT_LT(rd.worst_percent, 0.9 * ra.worst_percent);
  // Once a second pair is learned, the later corrections take step_gain again.
  EXPECT_DOUBLE_EQ(d.pending().gain, d.state().gain * full_step.learning.step_gain);

  EXPECT_EQ(MatrixLearningOriginFromString("always"), MatrixLearningOrigin::kAlways);
  EXPECT_EQ(ToString(MatrixLearningOriginFromString("none")), "none");
  try {
    MatrixLearningOriginFromString("drifting");
    FAIL() << "unknown origin accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'drifting' (none | always | auto)"), std::string::npos);
  }
  std::string error;
  MatrixLearningOptions bad = origin.learning;
  bad.origin_step_gain = 1.5;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.origin_step_gain must lie in (0, 1]");
}

TEST(MultiChannelLearning, AResumedSessionLearnsAsTheUninterruptedOne) {
  FakeMultiChannelPlant plant = MakeTwoPostPlant(kFs, 0.6, kNoise);
  const Eigen::MatrixXd reference = plant.Simulate(RoadDrives(2, 5, 0.01));
  const auto model = InverseOf(plant, TwentyPercentWrong(2));
  for (const MatrixLearningOrigin origin :
       {MatrixLearningOrigin::kNone, MatrixLearningOrigin::kAlways}) {
    for (MatrixLearningMode mode :
         {MatrixLearningMode::kLeastSquares, MatrixLearningMode::kBroyden}) {
      SCOPED_TRACE(ToString(mode) + ", origin " + ToString(origin));
      MultiChannelOptions options = SessionOptions(mode, 4);
      options.learning.origin = origin;
      MultiChannelSession whole(reference, kFs, plant.drives(), plant.responses(), options, model);
      PlayToTheEnd(whole, plant);
      MultiChannelSession first(reference, kFs, plant.drives(), plant.responses(), options, model);
      for (int i = 0; i < 3; ++i) {
        first.SubmitResponse(plant.Play(first.pending().drive_m,
                                        static_cast<std::uint64_t>(first.pending().index) + 1));
      }
      ASSERT_EQ(first.state().learned.pairs, origin == MatrixLearningOrigin::kAlways ? 3 : 2);
      const std::string text = SerializeMultiChannelState(first.state());
      MultiChannelSession resumed =
          MultiChannelSession::Resume(DeserializeMultiChannelState(text), model);
      EXPECT_LE((resumed.pending().drive_m - first.pending().drive_m).cwiseAbs().maxCoeff(), 0.0);
      PlayToTheEnd(resumed, plant);
      ASSERT_EQ(resumed.history().size(), whole.history().size());
      for (std::size_t i = 0; i < whole.history().size(); ++i) {
        EXPECT_DOUBLE_EQ(resumed.history()[i].worst_percent, whole.history()[i].worst_percent) << i;
      }
      EXPECT_LE((resumed.best_drive() - whole.best_drive()).cwiseAbs().maxCoeff(), 0.0);
      // Sums saved by one mode do not resume under the other.
      MultiChannelSessionState other = DeserializeMultiChannelState(text);
      other.options.learning.mode = mode == MatrixLearningMode::kBroyden
                                        ? MatrixLearningMode::kLeastSquares
                                        : MatrixLearningMode::kBroyden;
      EXPECT_THROW(MultiChannelSession::Resume(other, model), std::invalid_argument);
    }
  }
  // The measured prior: the options are in the state, the distance in the inverse the campaign
  // builds again from its identification run.
  Eigen::MatrixXd distance = Eigen::MatrixXd::Constant(model->grid().bins(), 2, -1.0);
  distance.topRows(distance.rows() / 8).setConstant(0.05);
  const auto measured_model =
      std::make_shared<const MultiChannelInverse>(model->WithModelDistance(distance));
  MultiChannelOptions options = SessionOptions(MatrixLearningMode::kLeastSquares, 4);
  options.learning.prior = MatrixLearningPrior::kMeasured;
  options.learning.prior_std_min = 0.02;
  MultiChannelSession whole(reference, kFs, plant.drives(), plant.responses(), options,
                            measured_model);
  PlayToTheEnd(whole, plant);
  MultiChannelSession first(reference, kFs, plant.drives(), plant.responses(), options,
                            measured_model);
  for (int i = 0; i < 3; ++i) {
    first.SubmitResponse(plant.Play(first.pending().drive_m,
                                    static_cast<std::uint64_t>(first.pending().index) + 1));
  }
  const MultiChannelSessionState read =
      DeserializeMultiChannelState(SerializeMultiChannelState(first.state()));
  EXPECT_EQ(read.options.learning.prior, MatrixLearningPrior::kMeasured);
  EXPECT_EQ(read.options.learning.prior_std_min, 0.02);
  MultiChannelSession resumed = MultiChannelSession::Resume(read, measured_model);
  PlayToTheEnd(resumed, plant);
  ASSERT_EQ(resumed.history().size(), whole.history().size());
  for (std::size_t i = 0; i < whole.history().size(); ++i) {
    EXPECT_DOUBLE_EQ(resumed.history()[i].worst_percent, whole.history()[i].worst_percent) << i;
  }
  EXPECT_LE((resumed.best_drive() - whole.best_drive()).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace rigloop::correction
