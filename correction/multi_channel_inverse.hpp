// The inverse of a matrix model for drive correction with several drives and controlled
// responses (docs/correction.md, "Several channels"): FrequencyDomainInverse (inverse.hpp) per bin
// for an n_r x n_d G. On the bins of a FrequencyGrid, with B the band mask and W the optional
// validity weight, as in inverse.hpp:
//   full:      L(w) = W B (G^H G + lambda I)^-1 G^H   (n_d x n_r), lambda = regularisation *
//              max over the band of sigma_max(G)^2 (the single-channel lambda is the 1 x 1 case,
//              max |G|^2): a Tikhonov-regularised pseudo-inverse, the least-squares drive change
//              for an error in every controlled channel;
//   diagonal:  L = diag(W B conj(G_ii) / (|G_ii|^2 + lambda_i)), lambda_i = regularisation *
//              max_band |G_ii|^2 (n_d = n_r; drive i corrected from controlled channel i alone,
//              the coupling ignored: the comparison the multi-axis issue asks for);
//   Q(w) the same raised-cosine low-pass, the update Q[u + gamma L e] per bin on every channel.
// Convergence of u_{k+1} = Q[u_k + gamma L (r - G u_k)] is governed by Q (I - gamma L G) in drive
// space (n_d x n_d); CheckConvergence reports its largest singular value over the active band
// (a contraction in the 2-norm when < 1). When n_d > n_r (more drives than controlled channels)
// I - gamma L G has singular value 1 on G's null space whatever L (drive directions the controlled
// channels do not see, which the iteration neither corrects nor amplifies), so the check uses the
// error-space form Q (I - gamma G L) (n_r x n_r) there; for n_r > n_d the error-space form has
// the singular value 1 on the errors no drive can reach, so the drive-space form is used.
// Units: as the signals (drives m, responses in their SI units).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "correction/inverse.hpp"
#include "correction/multi_channel_signals.hpp"
#include "correction/spectral.hpp"

namespace rigloop::correction {

enum class CouplingMode { kFull, kDiagonal };
std::string ToString(CouplingMode mode);  // "full", "diagonal"
// @throws std::invalid_argument naming the known modes.
CouplingMode CouplingModeFromString(const std::string& name);

// The worst singular value of Q (I - gamma L G) (or Q (I - gamma G L), see above) over the band.
struct MatrixConvergenceReport {
  bool ok = false;          // max_factor < 1
  double max_factor = 0.0;  // largest singular value over the checked bins
  double worst_frequency_hz = 0.0;
  Eigen::Index checked_bins = 0;
  bool drive_space = true;  // true: I - gamma L G (n_d x n_d); false: I - gamma G L
  std::string message;      // one line
};

class MultiChannelInverse {
 public:
  // Builds L and Q for records of `record_length` samples at `sample_rate_hz` from G on the grid.
  // @throws std::invalid_argument if the options are invalid, G returns the wrong number of
  //         matrices, matrices of another shape than the first (naming the bin), non-finite
  //         values, an empty matrix, or vanishes over the whole band (naming the channel for the
  //         diagonal mode), or if the diagonal mode is asked for a non-square G.
  static MultiChannelInverse Build(const MatrixResponseFn& g, Eigen::Index record_length,
                                   double sample_rate_hz, const InverseOptions& options,
                                   CouplingMode mode = CouplingMode::kFull,
                                   const WeightFn& weight = {});

  const FrequencyGrid& grid() const { return grid_; }
  double sample_rate_hz() const { return sample_rate_hz_; }
  const InverseOptions& options() const { return options_; }
  CouplingMode mode() const { return mode_; }
  Eigen::Index drives() const { return nd_; }     // n_d
  Eigen::Index responses() const { return nr_; }  // n_r
  // lambda per drive channel: all equal for the full inverse, lambda_i for the diagonal one.
  const Eigen::VectorXd& lambda() const { return lambda_; }
  const Eigen::VectorXd& robustness_filter() const { return q_; }  // Q on the grid (real)
  const Eigen::VectorXd& active_band() const { return band_; }     // B W on the grid
  Eigen::MatrixXcd ModelAt(Eigen::Index bin) const;                // G, n_r x n_d
  Eigen::MatrixXcd InverseAt(Eigen::Index bin) const;              // L, n_d x n_r
  std::vector<Eigen::MatrixXcd> ModelResponse() const;             // G on every bin
  // The same inverse (grid, band and weight B W, Q, lambda, mode) of another G on the grid: L
  // recomputed per bin from `g_on_grid` with this inverse's lambda (the learned response of
  // multi_channel_learning.hpp; lambda stays the identified model's, as for one channel).
  // @throws std::invalid_argument if g_on_grid has not one finite n_r x n_d matrix per bin.
  MultiChannelInverse WithModelResponse(const std::vector<Eigen::MatrixXcd>& g_on_grid) const;
  // The model's measured relative distance per bin and controlled channel (bins x n_r: >= 0
  // where measured, < 0 where not; empty: nothing measured), the per-bin prior of
  // multi_channel_learning.hpp (MatrixLearningPrior::kMeasured; frf_matrix.hpp's
  // ModelDistanceFromH1). Kept by WithModelResponse: it describes the identified model.
  const Eigen::MatrixXd& model_distance() const { return model_distance_; }
  // The same inverse with `distance` as its model_distance().
  // @throws std::invalid_argument unless distance is bins x n_r and finite (or empty).
  MultiChannelInverse WithModelDistance(const Eigen::MatrixXd& distance) const;

  // L e (non-causal, zero-padded): N x n_r -> N x n_d.
  // @throws std::invalid_argument if e has not grid().record_length rows or n_r columns.
  Eigen::MatrixXd ApplyInverse(const Eigen::Ref<const Eigen::MatrixXd>& e) const;
  // G u on the grid: N x n_d -> N x n_r (the model's prediction, circular over the padded length).
  Eigen::MatrixXd ApplyModel(const Eigen::Ref<const Eigen::MatrixXd>& u) const;
  // Q[u + gamma L e]: u N x n_d, e N x n_r -> N x n_d.
  Eigen::MatrixXd Update(const Eigen::Ref<const Eigen::MatrixXd>& u,
                         const Eigen::Ref<const Eigen::MatrixXd>& e, double gamma) const;
  // Q[u + gamma_k L e] with one gamma per bin of grid() (a gain that differs by band).
  // @throws std::invalid_argument as Update, or if gamma has not grid().bins() finite values.
  Eigen::MatrixXd Update(const Eigen::Ref<const Eigen::MatrixXd>& u,
                         const Eigen::Ref<const Eigen::MatrixXd>& e,
                         const Eigen::VectorXd& gamma) const;
  // Q is 0 at and beyond this frequency.
  double StopFrequencyHz() const;
  // The largest singular value of Q (I - gamma L G_check) over the active band (B W >= 0.5),
  // G_check one n_r x n_d matrix per bin; optional per-bin mask of the trusted bins (>= 0.5).
  // @throws std::invalid_argument if g_check or trusted have the wrong size or shape.
  MatrixConvergenceReport CheckConvergence(const std::vector<Eigen::MatrixXcd>& g_check,
                                           double gamma, const Eigen::VectorXd& trusted = {}) const;

 private:
  FrequencyGrid grid_;
  double sample_rate_hz_ = 0.0;
  InverseOptions options_;
  CouplingMode mode_ = CouplingMode::kFull;
  Eigen::Index nd_ = 0;
  Eigen::Index nr_ = 0;
  // One column per matrix entry, one row per bin: g_.col(r + n_r d) = G_rd, l_.col(d + n_d r) =
  // L_dr.
  Eigen::MatrixXcd g_;
  Eigen::MatrixXcd l_;
  Eigen::VectorXd q_;
  Eigen::VectorXd band_;
  Eigen::VectorXd lambda_;
  Eigen::MatrixXd model_distance_;
};

}  // namespace rigloop::correction
