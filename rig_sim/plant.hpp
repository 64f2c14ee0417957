// The one interface every plant implements: the CVODE rig simulator, the seed paper's numerical
// plant, the test plants and, later, a bridge to a real rig controller. It knows nothing of the
// simulator's internals. SI units: drive and displacement in m, force in N, rates in Hz.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "core/rig_limits.hpp"

namespace rigloop::rig_sim {

// What one replay of a drive produced. Displacement and force have one sample per drive sample.
struct PlantResponse {
  Eigen::VectorXd displacement_m;
  Eigen::VectorXd force_n;     // zero-length where the plant has no force channel
  bool stroke_limit_hit = false;  // the piston reached an end stop
  bool valve_saturated = false;   // the valve command or spool reached +/-100 %
};

struct PlayOptions {
  // Selects the measurement-noise realisation. Replaying the same drive with the same
  // noise_stream gives a bit-identical response (idempotent re-sends); a different stream gives
  // fresh noise, as a real rig would. Campaigns derive it from campaign id and iteration.
  std::uint64_t noise_stream = 0;
};

class Plant {
 public:
  virtual ~Plant() = default;

  // The rig's identity on the DDS domain (the key of drives and responses).
  virtual const std::string& rig_id() const = 0;
  // Output (and drive) sample rate in Hz.
  virtual double sample_rate_hz() const = 0;
  // The limits no drive may exceed.
  virtual core::RigLimits limits() const = 0;
  // The rms of what the displacement measurement adds to the true position, transducer noise
  // and quantisation together, m; 0 when the plant does not know it. A campaign's noise floor
  // is this over rms(r) (docs/correction.md, "Noise floor").
  virtual double measurement_noise_rms_m() const { return 0.0; }

  // Plays the whole drive (displacement command in m at sample_rate_hz()) from the rig's rest
  // state and returns the measured response.
  // @throws std::invalid_argument "drive refused: ..." if the drive fails core::CheckDrive
  //         against limits() and sample_rate_hz() (empty, NaN/inf, another rate, beyond a limit
  //         from rest), or if the plant's own motion guard predicts that the rig would leave
  //         its limits (Msp25Rig). A refused drive is never played, not even in part.
  virtual PlantResponse Play(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                             const PlayOptions& options) = 0;
};

// The check every Play makes before anything is played: core::CheckDrive from rest.
// @throws std::invalid_argument "drive refused: <the verdict's message>" if it refuses.
void RequireSafeDrive(const Eigen::VectorXd& drive_m, double sample_rate_hz,
                      double expected_rate_hz, const core::RigLimits& limits);

}  // namespace rigloop::rig_sim
