// A generic discrete transfer-function plant for tests of the identification and correction
// code, with an optional static output nonlinearity and seeded coloured noise:
//   y_lin(t) = B(q) / A(q) u(t - nk)
//   y(t)     = f(y_lin(t)) + C(q) / D(q) e(t),   e ~ N(0, noise_std²) white
// A, C, D monic (a_0 = c_0 = d_0 = 1), B = b_0 + b_1 q⁻¹ + ...; zero initial conditions. f is the
// identity when unset. Unit-free: the drive is "metres" only in that limits() applies to it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "rig_sim/plant.hpp"

namespace rigloop::rig_sim {

struct TransferFunctionPlantConfig {
  std::string rig_id = "tf-plant";
  double sample_rate_hz = 1024.0;
  core::RigLimits limits;
  Eigen::VectorXd b = Eigen::VectorXd::Ones(1);  // b_0 .. b_{nb-1}
  Eigen::VectorXd a = Eigen::VectorXd::Ones(1);  // 1, a_1 .. a_na
  int delay = 0;                                 // nk >= 0
  std::function<double(double)> output_nonlinearity;  // empty: identity
  double noise_std = 0.0;
  Eigen::VectorXd noise_c = Eigen::VectorXd::Ones(1);  // 1, c_1 ..
  Eigen::VectorXd noise_d = Eigen::VectorXd::Ones(1);  // 1, d_1 ..
  std::uint64_t seed = 1;

  // False with a message naming the field: empty or non-monic polynomials, NaN, delay < 0 ...
  bool Validate(std::string* error) const;
};

class TransferFunctionPlant final : public Plant {
 public:
  // @throws std::invalid_argument naming the field if !config.Validate().
  explicit TransferFunctionPlant(TransferFunctionPlantConfig config);

  const std::string& rig_id() const override { return config_.rig_id; }
  double sample_rate_hz() const override { return config_.sample_rate_hz; }
  core::RigLimits limits() const override { return config_.limits; }
  // displacement_m holds y; force_n is empty; the limit flags stay false.
  PlantResponse Play(const Eigen::VectorXd& drive, double sample_rate_hz,
                     const PlayOptions& options) override;

 private:
  TransferFunctionPlantConfig config_;
};

// y = (num / den) x with zero initial conditions; den monic. Exposed for tests.
Eigen::VectorXd FilterSignal(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                             const Eigen::VectorXd& x);

}  // namespace rigloop::rig_sim
