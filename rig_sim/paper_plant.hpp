// The seed paper's numerical plant (eqs. 10-12), integrated as a continuous system by CVODE and
// sampled, rather than discretised (its 60 Hz input sits next to a transmission zero, where ZOH
// and Tustin discretisations are off by 5 % and 335 %):
//   H(s) = 1 / (s² + 10 s + (2π 30)²) + 1 / (s² + 2 s + (2π 80)²)
//   w = L⁻¹{H(s) u(s)},  y = output_gain w³ (output_gain = 1e9),  f_s = 500 Hz
// States z1, dz1/dt, z2, dz2/dt with  z1'' = u - 10 z1' - (2π 30)² z1,  z2'' = u - 2 z2' -
// (2π 80)² z2,  w = z1 + z2; zero initial state. The drive samples u_k are reconstructed between
// samples by a natural cubic spline (default; in-band gain 0.9994 at 60 Hz / 500 Hz) or held
// (zero-order hold, as a DAC would, with a CVODE restart at every sample).
// The drive is dimensionless here (the paper's u = sin(2π 60 t)); limits() applies to it as if
// it were metres, so keep the config's limits in the drive's units.
#pragma once

#include <complex>
#include <cstdint>
#include <string>

#include "rig_sim/plant.hpp"

namespace rigloop::rig_sim {

enum class InputReconstruction { kCubicSpline, kZeroOrderHold };

struct PaperPlantConfig {
  std::string rig_id = "seed-paper-plant";
  double sample_rate_hz = 500.0;
  core::RigLimits limits{10.0, 1e4, 0.0, 1.0};  // |u| <= 10, |du/dt| <= 1e4 1/s
  double output_gain = 1e9;
  double noise_std = 0.0;  // white Gaussian noise added to y (seeded)
  std::uint64_t seed = 1;
  InputReconstruction input = InputReconstruction::kCubicSpline;
  double relative_tolerance = 1e-9;

  // False with a message naming the field when out of range.
  bool Validate(std::string* error) const;
};

class PaperPlant final : public Plant {
 public:
  // @throws std::invalid_argument naming the field if !config.Validate().
  explicit PaperPlant(PaperPlantConfig config = {});

  const std::string& rig_id() const override { return config_.rig_id; }
  double sample_rate_hz() const override { return config_.sample_rate_hz; }
  core::RigLimits limits() const override { return config_.limits; }
  // displacement_m holds y; force_n is empty.
  PlantResponse Play(const Eigen::VectorXd& drive, double sample_rate_hz,
                     const PlayOptions& options) override;

  // H(j 2π f) of eq. 10.
  static std::complex<double> LinearResponse(double frequency_hz);

 private:
  PaperPlantConfig config_;
};

}  // namespace rigloop::rig_sim
