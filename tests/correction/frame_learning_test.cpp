// Tests of correction/frame_learning: the frames' windows add up to one, the per-frame inverse
// without anything learned is the model's inverse, and on a plant whose gain changes along the
// record each frame learns its own part's gain where the record-long secant learns the average.
#include "correction/frame_learning.hpp"

#include <cmath>
#include <algorithm>
#include <complex>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "correction/spectral.hpp"
#include "tests/correction/fake_plant.hpp"

namespace rigloop::correction {
namespace {

using testing::FakeTfPlant;
using testing::MakeLoopPlant;

constexpr double kFs = 512.0;

Eigen::VectorXd BandNoise(Eigen::Index n, std::uint64_t seed, const FrequencyDomainInverse& inv) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1e-4);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = normal(rng);
  const Eigen::VectorXd mask = CosineBandMask(inv.grid().FrequenciesHz(kFs), 0.0, 30.0, 5.0);
  return FilterOnGrid(x, mask.cast<std::complex<double>>(), inv.grid().fft_length);
}

TEST(FrameGrid, WindowsAddUpToOneAtEverySample) {
  for (Eigen::Index n : {2, 7, 1000, 1024, 1025}) {
    for (double frame_s : {0.01, 0.5, 2.0, 5.0}) {
      const FrameGrid grid = FrameGrid::ForRecord(n, kFs, frame_s);
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(n);
      for (Eigen::Index j = 0; j < grid.frames(); ++j) {
        ASSERT_GE(grid.Begin(j), 0);
        ASSERT_LE(grid.Begin(j) + grid.Length(j), n);
        ASSERT_GT(grid.Length(j), 0) << "frame " << j << " of " << grid.frames();
        sum.segment(grid.Begin(j), grid.Length(j)) += grid.Window(j);
      }
      EXPECT_NEAR((sum.array() - 1.0).abs().maxCoeff(), 0.0, 1e-12)
          << n << " samples, " << frame_s << " s";
      EXPECT_GE(grid.fft_length, 4 * grid.hop);
    }
  }
  EXPECT_THROW(FrameGrid::ForRecord(100, kFs, 0.005), std::invalid_argument);
  EXPECT_THROW(FrameGrid::ForRecord(1, kFs, 1.0), std::invalid_argument);
}

// Sums that learned nothing (a pair of zero changes: the prior everywhere): the overlap-add of
// the frames' inverses is the record's inverse to 0.5 % of the step (the model interpolated
// from the record's grid, the frames' tails).
TEST(FrameInverse, WithNothingLearnedIsTheModelsInverse) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  const Eigen::Index n = 16 * 512;
  const auto inv = testing::InverseOf(plant, 1.0, n, kFs);
  LearningOptions options;
  const FrameGrid grid = FrameGrid::ForRecord(n, kFs, options.frame_s);
  std::vector<SecantSums> sums;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd noise(n);  // white: the noise estimate above the stop frequency is not 0
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1e-9);
  for (Eigen::Index i = 0; i < n; ++i) noise[i] = normal(rng);
  AddFramePair(*inv, grid, options, zero, noise, &sums);
  ASSERT_EQ(static_cast<Eigen::Index>(sums.size()), grid.frames());
  const FrameInverse frames = FrameInverse::Learn(*inv, grid, options, sums);
  const Eigen::VectorXd u = BandNoise(n, 11, *inv);
  const Eigen::VectorXd e = BandNoise(n, 13, *inv);
  const Eigen::VectorXd expected = inv->Update(u, e, 0.8);
  const Eigen::VectorXd got = frames.Update(u, e, 0.8);
  const Eigen::Index edge = 512;  // the record's own ends differ by the record's wrap-around
  const Eigen::VectorXd step = (expected - u).segment(edge, n - 2 * edge);
  const Eigen::VectorXd diff = (got - expected).segment(edge, n - 2 * edge);
  EXPECT_LT(diff.norm(), 5e-3 * step.norm()) << diff.norm() / step.norm();
}

// The plant's gain is 1.6 in the first half of the record and 1.0 in the second: frames in the
// first half learn 1.6 times the model, those in the second 1.0 (3-25 Hz: the frame's median
// within 6 %, every bin within 30 %), where the record-long secant learns about the average.
TEST(FrameInverse, LearnsEachPartsOwnGain) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 2e-6);
  const Eigen::Index n = 32 * 512;
  const auto inv = testing::InverseOf(plant, 1.0, n, kFs);
  LearningOptions options;
  const FrameGrid grid = FrameGrid::ForRecord(n, kFs, options.frame_s);
  const Eigen::VectorXd du = BandNoise(n, 7, *inv);
  Eigen::VectorXd dy = plant.Play(du, 1) - plant.Play(Eigen::VectorXd::Zero(n), 2);
  for (Eigen::Index i = 0; i < n; ++i) dy[i] *= i < n / 2 ? 1.6 : 1.0;
  std::vector<SecantSums> sums;
  AddFramePair(*inv, grid, options, du, dy, &sums);
  SecantSums record;
  AddSecantPair(*inv, options, du, dy, &record);
  const FrameInverse frames = FrameInverse::Learn(*inv, grid, options, sums);
  const Eigen::VectorXcd model = ModelOnFrames(*inv, grid);
  const Eigen::VectorXd f = Eigen::VectorXd::LinSpaced(grid.bins(), 0.0, grid.fft_length / 2) *
                            (kFs / static_cast<double>(grid.fft_length));
  int checked = 0;
  for (Eigen::Index j = 0; j < grid.frames(); ++j) {
    const Eigen::Index centre = j * grid.hop;
    const bool first = centre + grid.hop <= n / 2;
    const bool second = centre - grid.hop >= n / 2 && centre + grid.hop <= n;
    if (!first && !second) continue;  // across the change, or clipped at the record's end
    std::vector<double> ratios;
    for (Eigen::Index k = 0; k < grid.bins(); ++k) {
      if (f[k] < 3.0 || f[k] > 25.0) continue;
      ratios.push_back(std::abs(frames.responses()[static_cast<std::size_t>(j)][k] / model[k]));
    }
    // One pair per frame: a bin's estimate scatters by the response to the change before the
    // frame (the plant's memory across the window's edges), so the frame's median is checked
    // to 6 % and every bin to 30 %.
    std::sort(ratios.begin(), ratios.end());
    const double target = first ? 1.6 : 1.0;
    EXPECT_NEAR(ratios[ratios.size() / 2] / target, 1.0, 0.06) << "frame " << j;
    EXPECT_NEAR(ratios.front() / target, 1.0, 0.3) << "frame " << j;
    EXPECT_NEAR(ratios.back() / target, 1.0, 0.3) << "frame " << j;
    checked += static_cast<int>(ratios.size());
  }
  EXPECT_GT(checked, 1000);
  const Eigen::VectorXcd g = LearnedResponse(*inv, options, record);
  const Eigen::VectorXd fr = inv->grid().FrequenciesHz(kFs);
  for (Eigen::Index k = 0; k < g.size(); k += 97) {
    if (fr[k] < 3.0 || fr[k] > 25.0) continue;
    const double ratio = std::abs(g[k] / inv->model_response()[k]);
    EXPECT_GT(ratio, 1.1) << fr[k] << " Hz";
    EXPECT_LT(ratio, 1.5) << fr[k] << " Hz";
  }
}

TEST(FrameInverse, RejectsSumsOfOtherFrames) {
  FakeTfPlant plant = MakeLoopPlant(kFs, 20.0, 0.4, 0.0);
  const auto inv = testing::InverseOf(plant, 1.0, 4096, kFs);
  LearningOptions options;
  const FrameGrid grid = FrameGrid::ForRecord(4096, kFs, 1.0);
  std::vector<SecantSums> sums(3);
  EXPECT_THROW(AddFramePair(*inv, grid, options, Eigen::VectorXd::Zero(4096),
                            Eigen::VectorXd::Zero(4096), &sums),
               std::invalid_argument);
  EXPECT_THROW(FrameInverse::Learn(*inv, grid, options, sums), std::invalid_argument);
  std::vector<SecantSums> empty;
  EXPECT_THROW(AddFramePair(*inv, grid, options, Eigen::VectorXd::Zero(4000),
                            Eigen::VectorXd::Zero(4096), &empty),
               std::invalid_argument);
  LearningOptions bad;
  bad.frame_s = 0.0;
  std::string error;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.frame_s must be finite and > 0");
  bad = {};
  bad.frame_smoothing_bins = -1;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_EQ(error, "learning.frame_smoothing_bins must be >= 0");
}

}  // namespace
}  // namespace rigloop::correction
