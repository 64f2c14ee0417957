// The per-bin secant of trajectory_learning.hpp per time frame: the rig's incremental response
// learned and inverted frame by frame, so that on a reference whose content drifts along the
// record (a sweep) the bin 3f at time t uses what the replays measured at time t, not at the
// later time where the record-long spectrum puts 3f (docs/correction.md, "Time frames").
//
// Frames (FrameGrid): frame j = 0 .. J, J = ceil((N - 1) / H), centred at c_j = j H with the
// window w_j(n) = sin^2(pi (n - c_j + H) / (2 H)) on [c_j - H, c_j + H) clipped to the record;
// sum_j w_j(n) = 1 at every sample n (50 % overlap). Each frame is zero-padded to M_f >= 4 H
// samples (a fast length, spectral.hpp), its bins f_k = k fs / M_f.
// Per frame and per bin, with DU_j = FFT(w_j du), DY_j = FFT(w_j dy) for every pair (du, dy):
//   G_j = (S_uy,j + p_j G_p) / (S_uu,j + p_j),
//   p_j = (2 h + 1) S_nn,j / (prior_std^2 |G_p|^2) + frame_floor max_k S_uu,j(k),
// the estimate of trajectory_learning.hpp on the frame (h: frame_smoothing_bins, S_nn,j the mean
// |DY_j|^2 at or above the inverse's stop frequency, S_uu,j summed over the 2 h + 1 bins) with
// a floor relative to the frame's strongest change: a bin whose change is far below the
// frame's strongest is not trusted, since its DY_j is mostly what the strong part of the change
// made there (a harmonic of the fundamental's change), not the response to its own DU_j. The
// prior G_p is the record-long learned response (or the model), the band B W the inverse's,
// both interpolated linearly from its grid. The correction is the overlap-add
//   u_next = Q[u + gamma sum_j L_j (w_j e)],  L_j = B W conj(G_j) / (|G_j|^2 + lambda),
// lambda and Q the inverse's. Where no frame has learned anything (G_j = G_p) this is the
// inverse of G_p, L e, up to the interpolation and the frames' padding.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "correction/inverse.hpp"
#include "correction/trajectory_learning.hpp"

namespace rigloop::correction {

struct FrameGrid {
  Eigen::Index record_length = 0;  // N
  Eigen::Index hop = 0;            // H samples; a frame spans 2 H
  Eigen::Index fft_length = 0;     // M_f

  // Frames of frame_s seconds (2 H = round(frame_s fs), at least 4 samples).
  // @throws std::invalid_argument if frame_s fs < 4, frame_s is not finite, or the record has
  //         fewer than 2 samples.
  static FrameGrid ForRecord(Eigen::Index record_length, double sample_rate_hz, double frame_s);
  Eigen::Index frames() const;  // J + 1
  Eigen::Index bins() const { return fft_length / 2 + 1; }
  Eigen::Index Begin(Eigen::Index j) const;   // first sample of frame j
  Eigen::Index Length(Eigen::Index j) const;  // its samples within the record
  // w_j on [Begin(j), Begin(j) + Length(j)).
  Eigen::VectorXd Window(Eigen::Index j) const;
};

// Adds the pair (du, dy) to every frame's sums (one SecantSums per frame, on the frame's bins),
// after ageing the earlier pairs by options.forgetting, as AddSecantPair does for the record.
// @throws std::invalid_argument if the records do not have frames.record_length samples or are
//         not finite, the sums were made on other frames, or no frame bin lies at or above the
//         inverse's stop frequency.
void AddFramePair(const FrequencyDomainInverse& inverse, const FrameGrid& frames,
                  const LearningOptions& options, const Eigen::Ref<const Eigen::VectorXd>& du,
                  const Eigen::Ref<const Eigen::VectorXd>& dy, std::vector<SecantSums>* sums);

// The inverse of the learned response per frame.
class FrameInverse {
 public:
  // @pre sums has frames.frames() entries, each with at least one pair, on the frame's bins
  //      (throws std::invalid_argument otherwise).
  static FrameInverse Learn(const FrequencyDomainInverse& inverse, const FrameGrid& frames,
                            const LearningOptions& options, const std::vector<SecantSums>& sums);
  // The same with the prior G_p on the inverse's grid (the record-long learned response).
  static FrameInverse Learn(const FrequencyDomainInverse& inverse, const Eigen::VectorXcd& prior,
                            const FrameGrid& frames, const LearningOptions& options,
                            const std::vector<SecantSums>& sums);
  // Q[u + gamma sum_j L_j (w_j e)]. @pre u and e have frames.record_length samples.
  Eigen::VectorXd Update(const Eigen::Ref<const Eigen::VectorXd>& u,
                         const Eigen::Ref<const Eigen::VectorXd>& e, double gamma) const;
  const std::vector<Eigen::VectorXcd>& responses() const { return g_; }  // G_j

 private:
  FrameGrid frames_;
  Eigen::VectorXd q_;            // the inverse's Q on its grid
  Eigen::Index record_fft_ = 0;  // the inverse's grid length
  std::vector<Eigen::VectorXcd> g_;
  std::vector<Eigen::VectorXcd> l_;
};

// G_m and the band B W of the inverse on the frames' bins (linear interpolation on its grid).
Eigen::VectorXcd ModelOnFrames(const FrequencyDomainInverse& inverse, const FrameGrid& frames);
Eigen::VectorXd BandOnFrames(const FrequencyDomainInverse& inverse, const FrameGrid& frames);

}  // namespace rigloop::correction
