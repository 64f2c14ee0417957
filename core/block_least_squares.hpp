// Least squares on very long regressions without storing the regressor matrix: rows arrive in
// blocks and are folded into the triangular factor R of a QR factorisation of [Phi y], so
// memory is O(block x d) and the numerics are those of QR, not of the normal equations.
// Internal to the polynomial estimators.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "core/estimation_result.hpp"

namespace rigloop::core {

// One regressor column: scale * signal[t - lag], taken as 0 for t - lag < 0.
struct LaggedColumn {
  const double* signal = nullptr;
  int lag = 0;
  double scale = 1.0;
};

// out(r, j) = columns[j].scale * columns[j].signal[t0 + r - columns[j].lag] for r < rows.
// @pre out has at least `rows` rows and columns.size() columns.
void FillLaggedBlock(const std::vector<LaggedColumn>& columns, Eigen::Index t0,
                     Eigen::Index rows, Eigen::MatrixXd& out);

class QrLeastSquares {
 public:
  struct Solution {
    Eigen::VectorXd theta;               // argmin ||y - Phi theta||
    double residual_sum_squares = 0.0;   // ||y - Phi theta||^2
    bool rank_deficient = false;         // R has a (relatively) negligible pivot
    Eigen::MatrixXd unscaled_covariance; // (Phi^T Phi)^-1 = R^-1 R^-T
    Eigen::Index rows = 0;
  };

  explicit QrLeastSquares(Eigen::Index parameters, Eigen::Index block_rows = 1024);

  // Appends rows: phi is rows x parameters, y has rows entries.
  void Add(const Eigen::Ref<const Eigen::MatrixXd>& phi, const Eigen::Ref<const Eigen::VectorXd>& y);
  Solution Solve();

 private:
  void Flush();

  Eigen::Index p_;
  Eigen::Index block_rows_;
  Eigen::Index filled_ = 0;
  Eigen::Index total_rows_ = 0;
  Eigen::MatrixXd work_;  // (p+1 + block_rows) x (p+1); top p+1 rows hold R
};

// Gram matrix and cross vector of a regressor made of lagged signals, without forming it:
//   gram(i, j) = sum_t J(t, i) J(t, j),  cross(i) = sum_t J(t, i) target(t),
// J(t, j) = columns[j].scale * columns[j].signal[t - lag_j] (0 for t - lag_j < 0), over
// t = t_begin .. t_end-1. Columns sharing a signal pointer are shifts of one signal, so each
// entry is a lagged correlation: one dot product per distinct (signal pair, lag difference)
// over the bulk of the range plus a few edge terms. O(N (#signal pairs) (#lags)) instead of
// O(N d^2). @pre every signal and target readable on [0, t_end).
// Every function here takes an optional stop flag, read once per block or chunk of samples.
// @throws EstimationStopped when *stop is set.
void LaggedGram(const std::vector<LaggedColumn>& columns, const double* target,
                Eigen::Index t_begin, Eigen::Index t_end, Eigen::MatrixXd& gram,
                Eigen::VectorXd& cross, const StopFlag* stop = nullptr);

// One column of StreamedLaggedGram: scale * s_signal(t - lag), signals named by number.
struct StreamColumn {
  int signal = 0;
  int lag = 0;
  double scale = 1.0;
};

struct GramPlan;

// LaggedGram of signals that are produced piece by piece and never held whole (the PEM's
// filtered signals): the same sums in the same order, so gram and cross are LaggedGram's bit
// for bit, with O(piece) memory. The caller produces every signal over the pieces
// [piece_begin(c), piece_begin(c + 1)), c = 0 .. pieces() - 1, in order, keeping history()
// samples of each before the piece. A record too short for the bulk sums is one piece, held
// whole. @pre 0 <= t_begin <= t_end, every lag >= 0, signal numbers in [0, signals).
class StreamedLaggedGram {
 public:
  StreamedLaggedGram(const std::vector<StreamColumn>& columns, int signals, int target,
                     Eigen::Index t_begin, Eigen::Index t_end, const StopFlag* stop = nullptr);
  ~StreamedLaggedGram();
  StreamedLaggedGram(const StreamedLaggedGram&) = delete;
  StreamedLaggedGram& operator=(const StreamedLaggedGram&) = delete;

  int pieces() const { return static_cast<int>(begins_.size()) - 1; }
  Eigen::Index piece_begin(int c) const { return begins_[static_cast<std::size_t>(c)]; }
  Eigen::Index longest_piece() const;
  Eigen::Index history() const { return history_; }  // 2 x the largest lag
  // Piece c: at[s][j] is signal s at sample piece_begin(c) + j, readable for j in
  // [-min(history(), piece_begin(c)), piece length). Signals without a column may be null.
  // @throws EstimationStopped when the constructor's stop flag is set.
  void Add(int c, const std::vector<const double*>& at);
  // Once every piece was added; the sums start again from zero after it.
  void Finish(Eigen::MatrixXd& gram, Eigen::VectorXd& cross);

 private:
  std::vector<StreamColumn> columns_;
  int target_;
  Eigen::Index t_begin_, t_end_;
  const StopFlag* stop_;
  int max_lag_ = 0;
  Eigen::Index history_ = 0;
  std::unique_ptr<GramPlan> plan_;
  std::vector<Eigen::Index> begins_;
  std::vector<bool> used_;
  std::vector<std::vector<double>> head_, tail_;  // samples [0, ..) and [tail_origin_, t_end)
  Eigen::Index tail_origin_ = 0;
  Eigen::MatrixXd gram_;  // one piece: LaggedGram's result
  Eigen::VectorXd cross_;
};

// The signals of a StreamedLaggedGram pass: produced ones in windows of history + one piece
// (at(s) is the piece's first sample, history samples before it), data held whole read in
// place.
class PieceWindows {
 public:
  PieceWindows(int signals, Eigen::Index history, Eigen::Index longest_piece);
  void Allocate(int s);                      // s is produced piece by piece
  void SetWhole(int s, const double* whole);  // s is held whole: sample t at whole[t]
  void Begin(Eigen::Index t0);                // the piece starting at sample t0
  double* at(int s) { return at_[static_cast<std::size_t>(s)]; }
  const std::vector<const double*>& read() const { return read_; }
  // After a piece of len samples: its last history samples become the next one's history.
  void Shift(Eigen::Index len);
  Eigen::Index history() const { return history_; }

 private:
  Eigen::Index history_;
  Eigen::Index size_;
  std::vector<std::vector<double>> buffers_;
  std::vector<const double*> whole_;
  std::vector<double*> at_;
  std::vector<const double*> read_;
};

// Least squares of y(t) on the lagged columns over t = t_begin .. t_end-1 for a start, by the
// normal equations from LaggedGram (O(N x lags) instead of the O(N d^2) of a QR on the
// regressor): a start only has to lie in the basin of the optimum, which the minimiser then
// finds to its own tolerance. When the Gram matrix is too ill-conditioned for that (reciprocal
// condition below 1e-10, about 5 digits left) the QR least squares below is used.
Eigen::VectorXd StartLeastSquares(const std::vector<LaggedColumn>& columns, const double* y,
                                  Eigen::Index t_begin, Eigen::Index t_end,
                                  const StopFlag* stop = nullptr);

// Least squares of y(t) on the lagged columns over t = t_begin .. t_end-1, in blocks.
QrLeastSquares::Solution LaggedLeastSquares(const std::vector<LaggedColumn>& columns,
                                            const double* y, Eigen::Index t_begin,
                                            Eigen::Index t_end, const StopFlag* stop = nullptr);

}  // namespace rigloop::core
