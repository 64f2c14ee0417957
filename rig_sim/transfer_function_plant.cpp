#include "rig_sim/transfer_function_plant.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "rig_sim/noise.hpp"

namespace rigloop::rig_sim {
namespace {

bool Monic(const Eigen::VectorXd& p) {
  return p.size() >= 1 && p.allFinite() && std::abs(p[0] - 1.0) < 1e-12;
}

TransferFunctionPlantConfig Validated(TransferFunctionPlantConfig c) {
  std::string error;
  if (!c.Validate(&error)) throw std::invalid_argument("transfer-function plant: " + error);
  return c;
}

}  // namespace

bool TransferFunctionPlantConfig::Validate(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (rig_id.empty()) return fail("rig_id must not be empty");
  if (!(sample_rate_hz > 0 && std::isfinite(sample_rate_hz))) {
    return fail("sample_rate_hz must be finite and > 0");
  }
  std::string limits_error;
  if (!limits.Validate(&limits_error)) return fail("limits." + limits_error);
  if (b.size() == 0 || !b.allFinite()) return fail("b must be non-empty and finite");
  if (!Monic(a)) return fail("a must be monic (a_0 = 1) and finite");
  if (delay < 0) return fail("delay must be >= 0");
  if (!(noise_std >= 0 && std::isfinite(noise_std))) return fail("noise_std must be >= 0");
  if (!Monic(noise_c)) return fail("noise_c must be monic (c_0 = 1) and finite");
  if (!Monic(noise_d)) return fail("noise_d must be monic (d_0 = 1) and finite");
  return true;
}

Eigen::VectorXd FilterSignal(const Eigen::VectorXd& num, const Eigen::VectorXd& den,
                             const Eigen::VectorXd& x) {
  const Eigen::Index n = x.size();
  Eigen::VectorXd y(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    double acc = 0.0;
    for (Eigen::Index k = 0; k < num.size() && k <= t; ++k) acc += num[k] * x[t - k];
    for (Eigen::Index k = 1; k < den.size() && k <= t; ++k) acc -= den[k] * y[t - k];
    y[t] = acc / den[0];
  }
  return y;
}

TransferFunctionPlant::TransferFunctionPlant(TransferFunctionPlantConfig config)
    : config_(Validated(std::move(config))) {}

PlantResponse TransferFunctionPlant::Play(const Eigen::VectorXd& drive, double sample_rate_hz,
                                          const PlayOptions& options) {
  RequireSafeDrive(drive, sample_rate_hz, config_.sample_rate_hz, config_.limits);
  const Eigen::Index n = drive.size();
  Eigen::VectorXd delayed = Eigen::VectorXd::Zero(n);
  if (config_.delay < n) delayed.tail(n - config_.delay) = drive.head(n - config_.delay);
  Eigen::VectorXd y = FilterSignal(config_.b, config_.a, delayed);
  if (config_.output_nonlinearity) {
    for (Eigen::Index t = 0; t < n; ++t) y[t] = config_.output_nonlinearity(y[t]);
  }
  if (config_.noise_std > 0) {
    GaussianNoise noise(MixSeed(config_.seed, options.noise_stream), config_.noise_std);
    Eigen::VectorXd e(n);
    for (Eigen::Index t = 0; t < n; ++t) e[t] = noise.Next();
    y += FilterSignal(config_.noise_c, config_.noise_d, e);
  }
  PlantResponse out;
  out.displacement_m = std::move(y);
  return out;
}

}  // namespace rigloop::rig_sim
