// The MIMO model a multi-channel campaign inverts, as data, and its file DIR/model.json: what a
// later campaign on the same rig needs to rebuild that inverse exactly without an identification
// run (`rigloop campaign --model FILE` on a road simulator), and what a resumed campaign of that
// kind finds its model in (docs/correction.md, "Reusing a model on several channels").
//   ss, ssest:  G(z) = C (zI - A)^-1 B + D, z = exp(i omega), n_r x n_d (A n x n, B n x n_d,
//               C n_r x n, D n_r x n_d);
//   with a low band (low_band_hz > 0): G = W G_low(z^d) + (1 - W) G, W a raised cosine of the
//               frequency, 1 below low_band_hz / 2 and 0 above low_band_hz, G_low the model
//               fitted at fs / d (d = low_band_decimation), its omega d clamped to pi;
//   frf:        G = the H1 table, linearly interpolated, weighted by its multiple coherence.
// Every method keeps the identification run's H1 matrix: the frf model itself, and for the
// state-space models what the convergence check and the learning's measured prior compare with.
// The file (schema rigloop.multi_channel_model/1) holds every number with 17 significant digits,
// so the G rebuilt is bit for bit the G inverted. Units: SI (drives m; each controlled channel
// in its quantity's unit), frequencies Hz, omega rad/sample.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/state_space_model.hpp"
#include "correction/frf_matrix.hpp"
#include "correction/multi_channel_inverse.hpp"
#include "services/campaign/multi_channel_campaign.hpp"

namespace rigloop::services {

inline constexpr const char* kMultiChannelModelSchema = "rigloop.multi_channel_model/1";

struct MultiChannelModel {
  MultiChannelMethod method = MultiChannelMethod::kSubspace;
  std::string name;  // "ss(12, moesp)", "H1", "ss(16, moesp) + low ss(6, /16)"
  double sample_rate_hz = 0.0;
  std::vector<std::string> drives, drive_units;            // n_d; units "m"
  std::vector<std::string> controlled, controlled_units;   // n_r; "m", "N", "m/s^2"
  core::StateSpaceModel state_space;                       // ss, ssest
  double low_band_hz = 0.0;                                // > 0: blended with low_band
  int low_band_decimation = 0;
  core::StateSpaceModel low_band;
  correction::FrfMatrixEstimate h1;                        // the identification run's
  correction::MatrixConvergenceReport check;               // as its campaign found it
  std::vector<std::string> candidates;                     // every fit and its check

  // G(omega) of the method (above).
  correction::MatrixResponseFn Response() const;
  // The weight the inverse is built with: frf the multiple coherence of h1 (`threshold`, in
  // (0, 1)); a state-space model none (an empty function).
  correction::WeightFn Weight(double threshold) const;
};

// model.json's text (one line per member, every number to 17 significant digits).
std::string MultiChannelModelJson(const MultiChannelModel& model);

// Parses a model.json; `source` names it in messages.
// @throws std::invalid_argument "<source>: ..." naming the problem: not JSON, a single-channel
//         campaign's model.json, another schema or version, an unknown method, a missing or
//         non-finite number (NaN is written as null), channel lists that are empty, of
//         different lengths or with a name twice, matrices whose shapes do not make an
//         n_r x n_d model, an H1 table that is not n_r x n_d on evenly spaced bins from 0 Hz, or
//         a G that is not finite on the unit circle.
MultiChannelModel ParseMultiChannelModel(const std::string& json_text, const std::string& source);
// The file at `path` (one line naming it when it cannot be read), as ParseMultiChannelModel;
// `option` ("--model") starts the messages.
MultiChannelModel LoadMultiChannelModel(const std::string& path, const std::string& option);

// What the campaign checks before anything is played: the model's rate is the rig's, its drive
// channels are `drives` and its controlled channels are `controlled` (names and order), each
// controlled channel's unit is `controlled_units`' (the rig's), and its method is `method`.
// @throws std::invalid_argument "<source>: ..." naming the first mismatch and both values.
void RequireModelFits(const MultiChannelModel& model, const std::string& source,
                      double sample_rate_hz, const std::vector<std::string>& drives,
                      const std::vector<std::string>& controlled,
                      const std::vector<std::string>& controlled_units, MultiChannelMethod method);

}  // namespace rigloop::services
