#include "core/polynomial_filter.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>

#include "core/block_least_squares.hpp"
#include "tests/support/eigen_compare.hpp"

namespace rigloop::core {
namespace {

using rigloop::testing::AllNearAbs;
using rigloop::testing::AllNearRel;

Eigen::VectorXd Random(Eigen::Index n, std::mt19937& rng, double scale = 1.0) {
  std::normal_distribution<double> dist(0.0, scale);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x(i) = dist(rng);
  return x;
}

// A stable denominator of order na: the product of first-order factors with poles drawn in
// (-0.9, 0.9).
Eigen::VectorXd StableDenominator(int na, std::mt19937& rng) {
  std::uniform_real_distribution<double> pole(-0.9, 0.9);
  Eigen::VectorXd den = Eigen::VectorXd::Ones(1);
  for (int k = 0; k < na; ++k) {
    Eigen::VectorXd factor(2);
    factor << 1.0, -pole(rng);
    den = PolyMultiply(den, factor);
  }
  return den;
}

// The difference equation written out, as the reference.
Eigen::VectorXd NaiveFilter(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                            const Eigen::VectorXd& x, int delay) {
  Eigen::VectorXd y = Eigen::VectorXd::Zero(x.size());
  for (Eigen::Index t = 0; t < x.size(); ++t) {
    double acc = 0.0;
    for (Eigen::Index k = 0; k < num.size(); ++k) {
      if (t - delay - k >= 0) acc += num(k) * x(t - delay - k);
    }
    for (Eigen::Index k = 1; k < den.size(); ++k) {
      if (t - k >= 0) acc -= den(k) * y(t - k);
    }
    y(t) = acc / den(0);
  }
  return y;
}

TEST(PolynomialFilterTest, MatchesDifferenceEquationForAllOrders) {
  std::mt19937 rng(5);
  const Eigen::VectorXd x = Random(1500, rng);  // spans several internal blocks
  for (int na = 0; na <= 12; ++na) {
    for (int delay = 0; delay <= 3; ++delay) {
      Eigen::VectorXd den = StableDenominator(na, rng);
      den *= 2.0;  // a non-monic denominator exercises the normalisation
      const Eigen::VectorXd num = Random(1 + (na + delay) % 5, rng);
      const Eigen::VectorXd y = Filter(num, den, x, delay);
      EXPECT_TRUE(AllNearAbs(y, NaiveFilter(num, den, x, delay), 1e-9))
          << "na=" << na << " delay=" << delay;
    }
  }
  EXPECT_THROW(Filter(Eigen::VectorXd::Ones(1), Eigen::VectorXd::Zero(1), x), std::invalid_argument);
}

// The filter's arithmetic written out in its documented order, as the reference of the exact
// tests: coefficients divided by den0 first; per sample tap 0 (or 0 when it reads before t = 0),
// then + each later tap that reads at t >= 0, then - den_k y(t - k) for k = na down to 1.
Eigen::VectorXd OrderedFilter(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                              const Eigen::VectorXd& x, int delay) {
  const Eigen::VectorXd b = num / den(0);
  const Eigen::VectorXd a = den / den(0);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(x.size());
  for (Eigen::Index t = 0; t < x.size(); ++t) {
    double s = 0.0;
    for (Eigen::Index k = 0; k < b.size(); ++k) {
      const Eigen::Index i = t - delay - k;
      if (i < 0) continue;
      s = k == 0 ? b(0) * x(i) : s + b(k) * x(i);
    }
    for (Eigen::Index k = a.size() - 1; k >= 1; --k) {
      if (t - k >= 0) s -= a(k) * y(t - k);
    }
    y(t) = s;
  }
  return y;
}

// Whichever of its passes FilterRaw takes (the moving average and the recursion fused in one
// loop for the low orders, in separate block passes for the others and for the first samples),
// its outputs are the written-out arithmetic exactly (tolerance 0): orders 0-12, 0-9 taps,
// delays 0-3, the numerator 1 (a copy), a record of several blocks.
TEST(PolynomialFilterTest, FilterIsTheWrittenOutArithmeticBitForBit) {
  std::mt19937 rng(17);
  const Eigen::Index n = 1300;
  const Eigen::VectorXd x = Random(n, rng);
  for (int na = 0; na <= 12; ++na) {
    for (int taps = 0; taps <= 9; ++taps) {
      for (int delay = 0; delay <= 3; ++delay) {
        Eigen::VectorXd den = StableDenominator(na, rng);
        const bool copy = taps == 1 && delay % 2 == 0;
        if (!copy) den *= 1.5;
        const Eigen::VectorXd num = copy ? Eigen::VectorXd::Ones(1) : Random(taps, rng);
        EXPECT_TRUE(AllNearAbs(Filter(num, den, x, delay), OrderedFilter(num, den, x, delay), 0.0))
            << "na=" << na << " taps=" << taps << " delay=" << delay;
      }
    }
  }
}

// FilterRaw2 runs the two recursions interleaved but each with FilterRaw's arithmetic, so the
// outputs are those of two FilterRaw calls exactly (tolerance 0), for every order and delay.
TEST(PolynomialFilterTest, FilterRaw2IsTwoFilterRawCalls) {
  std::mt19937 rng(11);
  const Eigen::Index n = 1300;  // spans several internal blocks
  const Eigen::VectorXd x1 = Random(n, rng);
  const Eigen::VectorXd x2 = Random(n, rng);
  for (int na = 0; na <= 10; ++na) {
    for (int delay = 0; delay <= 2; ++delay) {
      Eigen::VectorXd den = StableDenominator(na, rng);
      den *= 1.5;
      const Eigen::VectorXd num =
          (na % 3 == 0 && delay == 0) ? Eigen::VectorXd::Ones(1) : Random(1 + na % 4, rng);
      const int nl = static_cast<int>(num.size());
      const int dl = static_cast<int>(den.size());
      Eigen::VectorXd y1(n), y2(n), z1(n), z2(n);
      FilterRaw(num.data(), nl, den.data(), dl, delay, x1.data(), y1.data(), n);
      FilterRaw(num.data(), nl, den.data(), dl, delay, x2.data(), y2.data(), n);
      FilterRaw2(num.data(), nl, den.data(), dl, delay, x1.data(), z1.data(), x2.data(), z2.data(),
                 n);
      EXPECT_TRUE(AllNearAbs(z1, y1, 0.0)) << "na=" << na << " delay=" << delay;
      EXPECT_TRUE(AllNearAbs(z2, y2, 0.0)) << "na=" << na << " delay=" << delay;
    }
  }
}

// A FilterStream run over random pieces, keeping only the history the numerator reads, gives
// the outputs of one FilterRaw call over the whole signal exactly (tolerance 0), alone and in
// pairs, for every order and delay.
TEST(PolynomialFilterTest, FilterStreamInPiecesIsFilterRaw) {
  std::mt19937 rng(12);
  const Eigen::Index n = 3000;
  const Eigen::VectorXd x1 = Random(n, rng);
  const Eigen::VectorXd x2 = Random(n, rng);
  std::uniform_int_distribution<Eigen::Index> piece(1, 700);
  for (int na = 0; na <= 11; ++na) {
    for (int delay = 0; delay <= 3; ++delay) {
      Eigen::VectorXd den = StableDenominator(na, rng);
      den *= 0.7;
      const Eigen::VectorXd num = (na % 4 == 0 && delay == 0) ? Eigen::VectorXd::Ones(1)
                                                              : Random(1 + (na + delay) % 10, rng);
      const int nl = static_cast<int>(num.size());
      const int dl = static_cast<int>(den.size());
      Eigen::VectorXd y1(n), y2(n);
      FilterRaw(num.data(), nl, den.data(), dl, delay, x1.data(), y1.data(), n);
      FilterRaw(num.data(), nl, den.data(), dl, delay, x2.data(), y2.data(), n);
      // The inputs arrive in windows holding `kept` samples before each piece.
      const Eigen::Index kept = delay + nl - 1;
      FilterStream one(num.data(), nl, den.data(), dl, delay);
      FilterStream two(num.data(), nl, den.data(), dl, delay);
      Eigen::VectorXd z(n), z1(n), z2(n);
      for (Eigen::Index t0 = 0; t0 < n;) {
        const Eigen::Index len = std::min(piece(rng), n - t0);
        std::vector<double> w1(static_cast<std::size_t>(kept + len), 0.0), w2 = w1;
        for (Eigen::Index j = -std::min(t0, kept); j < len; ++j) {
          w1[static_cast<std::size_t>(kept + j)] = x1(t0 + j);
          w2[static_cast<std::size_t>(kept + j)] = x2(t0 + j);
        }
        const Eigen::Index avail = std::min(t0, kept);
        one.Run(w1.data() + kept, avail, z.data() + t0, len);
        two.Run2(w1.data() + kept, avail, z1.data() + t0, x2.data() + t0, t0, z2.data() + t0,
                 len);
        t0 += len;
      }
      EXPECT_TRUE(AllNearAbs(z, y1, 0.0)) << "na=" << na << " delay=" << delay;
      EXPECT_TRUE(AllNearAbs(z1, y1, 0.0)) << "na=" << na << " delay=" << delay;
      EXPECT_TRUE(AllNearAbs(z2, y2, 0.0)) << "na=" << na << " delay=" << delay;
    }
  }
}

TEST(PolynomialFilterTest, RootsRoundTripAndReflection) {
  Eigen::VectorXcd roots(3);
  roots << std::complex<double>(0.5, 0.3), std::complex<double>(0.5, -0.3), 2.0;
  const Eigen::VectorXd p = PolyFromRoots(roots);
  // (1 - 2 z^-1)(1 - z^-1 + 0.34 z^-2) = 1 - 3 z^-1 + 2.34 z^-2 - 0.68 z^-3
  Eigen::VectorXd expected(4);
  expected << 1.0, -3.0, 2.34, -0.68;
  EXPECT_TRUE(AllNearAbs(p, expected, 1e-12));
  EXPECT_NEAR(MaxRootModulus(p), 2.0, 1e-10);
  const Eigen::VectorXd stable = ReflectIntoUnitCircle(p);
  EXPECT_NEAR(MaxRootModulus(stable), std::abs(std::complex<double>(0.5, 0.3)), 1e-10);
  EXPECT_NEAR(stable(0), 1.0, 1e-15);
  // Reflection keeps the magnitude response up to one constant factor (here 1/|2| ... = 2).
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(20, 0.0, 3.1);
  const Eigen::VectorXd ratio =
      PolyOnUnitCircle(p, omega).cwiseAbs().cwiseQuotient(PolyOnUnitCircle(stable, omega).cwiseAbs());
  EXPECT_TRUE(AllNearRel(ratio, Eigen::VectorXd::Constant(20, 2.0), 1e-9));
  // Already-stable polynomials are untouched.
  Eigen::VectorXd s(3);
  s << 1.0, -0.5, 0.06;
  EXPECT_TRUE(AllNearAbs(ReflectIntoUnitCircle(s), s, 0.0));
  // Leading zeros are not roots; trailing zeros are roots at 0.
  Eigen::VectorXd q(4);
  q << 0.0, 1.0, -0.5, 0.0;
  const Eigen::VectorXcd r = PolyRoots(q);
  ASSERT_EQ(r.size(), 2);
  EXPECT_NEAR(std::abs(r(0) - 0.5), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(r(1)), 0.0, 1e-15);
}

TEST(PolynomialFilterTest, LaggedGramMatchesDenseProducts) {
  std::mt19937 rng(9);
  const Eigen::Index n = 5000;
  const Eigen::VectorXd s1 = Random(n, rng);
  const Eigen::VectorXd s2 = Random(n, rng);
  const Eigen::VectorXd target = Random(n, rng);
  std::vector<LaggedColumn> cols = {{s1.data(), 1, -1.0}, {s1.data(), 2, -1.0},
                                    {s1.data(), 4, -1.0}, {s2.data(), 0, 1.0},
                                    {s2.data(), 3, 2.0},  {s1.data(), 0, 1.0}};
  for (Eigen::Index t_begin : {Eigen::Index{0}, Eigen::Index{3}, Eigen::Index{4990}}) {
    const Eigen::Index rows = n - t_begin;
    Eigen::MatrixXd j(rows, static_cast<Eigen::Index>(cols.size()));
    FillLaggedBlock(cols, t_begin, rows, j);
    Eigen::MatrixXd gram;
    Eigen::VectorXd cross;
    LaggedGram(cols, target.data(), t_begin, n, gram, cross);
    const Eigen::MatrixXd expected_gram = j.transpose() * j;
    const Eigen::VectorXd expected_cross = j.transpose() * target.tail(rows);
    EXPECT_TRUE(AllNearAbs(gram, expected_gram, 1e-9)) << "t_begin=" << t_begin;
    EXPECT_TRUE(AllNearAbs(cross, expected_cross, 1e-9)) << "t_begin=" << t_begin;
  }
}

// One entry of LaggedGram written out in its documented order (columns of lags k and l, every
// scale 1): sum_tau s1(tau) s2(tau + k - l) as the bulk sum over [lo, hi) in chunks of 2,048
// samples, each chunk in four lanes (lane j takes the samples 4i + j) reduced as (l0 + l2) +
// (l1 + l3) plus the samples after the last four, then the head edge [t_begin - k, lo) and the
// tail edge [hi, t_end - k) one sample at a time.
double OrderedGramEntry(const double* s1, const double* s2, int k, int l, int max_lag,
                        Eigen::Index t_begin, Eigen::Index t_end) {
  const Eigen::Index m = k - l;
  const Eigen::Index lo = std::max<Eigen::Index>(t_begin, max_lag);
  const Eigen::Index hi = t_end - max_lag;
  double bulk = 0.0;
  for (Eigen::Index c0 = lo; c0 < hi; c0 += 2048) {
    const Eigen::Index len = std::min<Eigen::Index>(2048, hi - c0);
    double lane[4] = {0.0, 0.0, 0.0, 0.0};
    Eigen::Index t = 0;
    for (; t + 4 <= len; t += 4) {
      for (int j = 0; j < 4; ++j) lane[j] += s1[c0 + t + j] * s2[c0 + t + j + m];
    }
    double tail = 0.0;
    for (; t < len; ++t) tail += s1[c0 + t] * s2[c0 + t + m];
    bulk += ((lane[0] + lane[2]) + (lane[1] + lane[3])) + tail;
  }
  const auto edge = [&](Eigen::Index a, Eigen::Index b) {
    double acc = 0.0;
    for (Eigen::Index tau = std::max<Eigen::Index>({a, 0, -m}); tau < b; ++tau) {
      acc += s1[tau] * s2[tau + m];
    }
    return acc;
  };
  return bulk + edge(t_begin - k, lo) + edge(hi, t_end - k);
}

// LaggedGram's bulk sums are the same arithmetic whichever loop runs them (four-wide on a
// processor with AVX, two two-wide sums on SSE2 alone, chosen at run time): every entry is the
// written-out lane order exactly (tolerance 0), for records of every length modulo 4 over one to
// three chunks, begin offsets 0-7 and signals at every offset modulo 32 bytes, with 1-6 lags
// of one signal (one to two sets of four products in a pass and each remainder).
TEST(PolynomialFilterTest, LaggedGramIsTheWrittenOutLaneOrderBitForBit) {
  std::mt19937 rng(29);
  const Eigen::Index longest = 6200;
  const Eigen::VectorXd pool = Random(3 * (longest + 8), rng);
  for (int lags = 1; lags <= 6; ++lags) {
    for (int offset = 0; offset < 4; ++offset) {
      for (const Eigen::Index n : {Eigen::Index{1100}, Eigen::Index{2101}, Eigen::Index{4098},
                                   Eigen::Index{4099}, longest}) {
        const Eigen::Index t_begin = (lags + offset + n) % 8;
        // Three signals from one pool, each at its own offset from a 32-byte boundary.
        const double* x = pool.data() + offset;
        const double* z = pool.data() + (longest + 8) + (offset + 1) % 4;
        const double* y = pool.data() + 2 * (longest + 8) + (offset + 3) % 4;
        std::vector<LaggedColumn> cols;
        std::vector<const double*> signal_of;
        std::vector<int> lag_of;
        for (int k = 0; k < lags; ++k) {
          cols.push_back({x, k, 1.0});
          signal_of.push_back(x);
          lag_of.push_back(k);
        }
        cols.push_back({z, 2, 1.0});
        signal_of.push_back(z);
        lag_of.push_back(2);
        const int max_lag = std::max(lags - 1, 2);
        Eigen::MatrixXd gram;
        Eigen::VectorXd cross;
        LaggedGram(cols, y, t_begin, n, gram, cross);
        const auto p = static_cast<Eigen::Index>(cols.size());
        Eigen::MatrixXd expected_gram(p, p);
        Eigen::VectorXd expected_cross(p);
        for (Eigen::Index i = 0; i < p; ++i) {
          const auto ui = static_cast<std::size_t>(i);
          expected_cross(i) =
              OrderedGramEntry(signal_of[ui], y, lag_of[ui], 0, max_lag, t_begin, n);
          for (Eigen::Index j = 0; j < p; ++j) {
            // The pair in LaggedGram's order: x's columns before z's, in one signal the larger
            // lag first.
            auto a = static_cast<std::size_t>(j < i ? j : i);
            auto b = static_cast<std::size_t>(j < i ? i : j);
            if (signal_of[a] == signal_of[b] && lag_of[a] < lag_of[b]) std::swap(a, b);
            expected_gram(i, j) = OrderedGramEntry(signal_of[a], signal_of[b], lag_of[a],
                                                   lag_of[b], max_lag, t_begin, n);
          }
        }
        EXPECT_TRUE(AllNearAbs(gram, expected_gram, 0.0))
            << "lags=" << lags << " offset=" << offset << " n=" << n;
        EXPECT_TRUE(AllNearAbs(cross, expected_cross, 0.0))
            << "lags=" << lags << " offset=" << offset << " n=" << n;
      }
    }
  }
}

// StreamedLaggedGram fed piece by piece from windows of history() samples gives LaggedGram's
// gram and cross exactly (tolerance 0): several signals, a signal that is also the target,
// lags 0-6, records that are one piece (short) and many, several begin offsets.
TEST(PolynomialFilterTest, StreamedLaggedGramIsLaggedGram) {
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> lag(0, 6);
  std::uniform_int_distribution<int> signal(0, 3);
  for (Eigen::Index n : {40, 500, 2100, 4500, 9001}) {
    std::vector<Eigen::VectorXd> s;
    for (int k = 0; k < 4; ++k) s.push_back(Random(n, rng));
    for (int trial = 0; trial < 6; ++trial) {
      const int target = trial % 2 == 0 ? 3 : 0;  // 0 also has columns
      std::vector<StreamColumn> stream_cols;
      std::vector<LaggedColumn> cols;
      for (int j = 0; j < 2 + trial; ++j) {
        const StreamColumn c{signal(rng) % 3, lag(rng), j % 2 == 0 ? 1.0 : -0.5};
        stream_cols.push_back(c);
        cols.push_back({s[static_cast<std::size_t>(c.signal)].data(), c.lag, c.scale});
      }
      const Eigen::Index t_begin = trial % 3 == 0 ? 0 : trial;
      Eigen::MatrixXd gram, streamed_gram;
      Eigen::VectorXd cross, streamed_cross;
      LaggedGram(cols, s[static_cast<std::size_t>(target)].data(), t_begin, n, gram, cross);
      StreamedLaggedGram streamed(stream_cols, 4, target, t_begin, n);
      const Eigen::Index h = streamed.history();
      std::vector<std::vector<double>> windows(4);
      for (int c = 0; c < streamed.pieces(); ++c) {
        const Eigen::Index t0 = streamed.piece_begin(c);
        const Eigen::Index len = streamed.piece_begin(c + 1) - t0;
        std::vector<const double*> at;
        for (std::size_t k = 0; k < 4; ++k) {
          windows[k].assign(static_cast<std::size_t>(h + len), 0.0);
          for (Eigen::Index j = -std::min(t0, h); j < len; ++j) {
            windows[k][static_cast<std::size_t>(h + j)] = s[k](t0 + j);
          }
          at.push_back(windows[k].data() + h);
        }
        streamed.Add(c, at);
      }
      streamed.Finish(streamed_gram, streamed_cross);
      EXPECT_TRUE(AllNearAbs(streamed_gram, gram, 0.0)) << "n=" << n << " trial=" << trial;
      EXPECT_TRUE(AllNearAbs(streamed_cross, cross, 0.0)) << "n=" << n << " trial=" << trial;
      if (n >= 4500) {
        EXPECT_GT(streamed.pieces(), 1);
      }
    }
  }
}

TEST(PolynomialFilterTest, BlockQrLeastSquaresMatchesDenseQr) {
  std::mt19937 rng(13);
  const Eigen::Index n = 3000;  // three blocks of 1024 and a partial one
  const Eigen::MatrixXd phi = Eigen::MatrixXd::NullaryExpr(
      n, 5, [&rng]() { return std::normal_distribution<double>(0.0, 1.0)(rng); });
  Eigen::VectorXd theta(5);
  theta << 1.0, -2.0, 0.5, 3.0, -0.25;
  const Eigen::VectorXd y = phi * theta + Random(n, rng, 0.1);
  QrLeastSquares ls(5, 1024);
  ls.Add(phi.topRows(1000), y.head(1000));
  ls.Add(phi.bottomRows(n - 1000), y.tail(n - 1000));
  const QrLeastSquares::Solution s = ls.Solve();
  const Eigen::VectorXd expected = phi.householderQr().solve(y);
  EXPECT_TRUE(AllNearAbs(s.theta, expected, 1e-10));
  EXPECT_NEAR(s.residual_sum_squares, (y - phi * expected).squaredNorm(), 1e-8);
  EXPECT_TRUE(AllNearRel(s.unscaled_covariance, (phi.transpose() * phi).inverse(), 1e-8, 1e-6));
  EXPECT_FALSE(s.rank_deficient);
  // A duplicated column is flagged.
  Eigen::MatrixXd bad(n, 2);
  bad.col(0) = phi.col(0);
  bad.col(1) = phi.col(0);
  QrLeastSquares ls2(2);
  ls2.Add(bad, y);
  EXPECT_TRUE(ls2.Solve().rank_deficient);
}

}  // namespace
}  // namespace rigloop::core
