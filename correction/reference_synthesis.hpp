// Road-like reference displacement profiles for a shock-absorber rig. A road's vertical profile
// has a displacement PSD falling as n^-w in spatial frequency (ISO 8608, waviness w = 2); driven at
// constant speed this is a temporal PSD S(f) ~ (f^2 + f_c^2)^(-w/2), band-limited here to
// [band_low_hz, band_high_hz] with raised-cosine edges. Discrete events (bumps and potholes:
// half-cosine pulses of 40 - 250 ms at seeded random times and signs) are added before the band
// limit. The profile starts and ends at rest (cosine ramp) with zero mean, and is scaled so that
// max|x| <= peak_displacement_m and max|dx/dt| <= peak_velocity_m_s, one of them with equality.
// Units: m, m/s, Hz, s.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace rigloop::correction {

struct RoadReferenceOptions {
  double duration_s = 60.0;
  double sample_rate_hz = 1024.0;
  std::uint64_t seed = 1;
  double band_low_hz = 0.3;
  double band_high_hz = 30.0;
  double transition_hz = 5.0;
  double corner_hz = 1.0;           // f_c: flattens the PSD below it
  double waviness = 2.0;            // w
  double events_per_minute = 6.0;   // bumps and potholes
  double event_level = 0.6;         // event amplitude relative to the random part's peak
  double peak_displacement_m = 0.05;
  double peak_velocity_m_s = 0.8;
  double taper_s = 1.0;
  bool Validate(std::string* error) const;
};

// @throws std::invalid_argument if the options are invalid (naming the field).
Eigen::VectorXd SynthesizeRoadReference(const RoadReferenceOptions& options);

// A logarithmic sine sweep x(t) = A sin(2 pi f0 (e^(c t) - 1) / c), c = ln(f1 / f0) / T, from
// start_hz to end_hz over the duration T, with a cosine ramp-in/out of taper_s: the frequency-
// by-frequency test of how far a correction reaches (each frequency is visited once, at full
// amplitude). Peak velocity 2 pi f1 A.
struct SweepReferenceOptions {
  double duration_s = 40.0;
  double sample_rate_hz = 1024.0;
  double start_hz = 1.0;
  double end_hz = 100.0;
  double amplitude_m = 0.002;
  double taper_s = 1.0;
  bool Validate(std::string* error) const;
};

// @throws std::invalid_argument if the options are invalid (naming the field).
Eigen::VectorXd SynthesizeSweepReference(const SweepReferenceOptions& options);

// How far a reference's content moves along the record (docs/correction.md, "The sweep: which
// model to invert"). The record without skip_s at each end is cut into `segments` equal parts; of
// each part (its mean removed, Hann window) the power-weighted geometric mean frequency
//   c_i = exp( sum_k P_k ln f_k / sum_k P_k ),  k over the bins above DC,
// and the drift is max_i c_i / min_i c_i over the parts that have power (1: the same content
// throughout; fewer than two such parts: 1). Road profiles of seeds 1-11 give 1.1-2.3, the 1-100
// Hz logarithmic sweep 27 (its parts are a factor 100^(1/4) apart).
struct ContentDriftOptions {
  int segments = 4;
  double skip_s = 1.0;  // the taper
  bool Validate(std::string* error) const;
};

// @throws std::invalid_argument if the options are invalid, fs <= 0, r holds NaN/inf, or a part
//         has fewer than 64 samples (naming the value).
double ContentDrift(const Eigen::VectorXd& r, double sample_rate_hz,
                    const ContentDriftOptions& options = {});

// The drift rule the session and the campaign share (learning.origin, learning.frames,
// nonlinear.use, identification.trajectory auto, inverse.harmonics.use): a reference too short
// for the parts of `options` (fewer than 64 samples each) counts as steady, else it drifts when
// its ContentDrift exceeds `limit`.
struct DriftVerdict {
  bool measured = false;  // long enough for ContentDrift
  double drift = 1.0;     // ContentDrift when measured
  bool drifting = false;  // measured and drift > limit
};
// @throws std::invalid_argument as ContentDrift, for anything but the length.
DriftVerdict JudgeContentDrift(const Eigen::VectorXd& r, double sample_rate_hz, double limit,
                               const ContentDriftOptions& options = {});

}  // namespace rigloop::correction
