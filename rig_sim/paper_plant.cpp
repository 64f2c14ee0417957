#include "rig_sim/paper_plant.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>
#include <vector>

#include "rig_sim/cvode_solver.hpp"
#include "rig_sim/noise.hpp"

namespace rigloop::rig_sim {
namespace {

const double kW1 = 2.0 * std::numbers::pi * 30.0;
const double kW2 = 2.0 * std::numbers::pi * 80.0;
constexpr double kC1 = 10.0;  // s coefficient of the 30 Hz section
constexpr double kC2 = 2.0;   // s coefficient of the 80 Hz section

// The drive reconstructed between its samples.
class Input {
 public:
  Input(const Eigen::VectorXd& u, double rate_hz, InputReconstruction mode)
      : u_(u), h_(1.0 / rate_hz), mode_(mode) {
    const Eigen::Index n = u.size();
    m_ = Eigen::VectorXd::Zero(n);
    if (mode != InputReconstruction::kCubicSpline || n < 3) return;
    // Natural cubic spline: M_{k-1} + 4 M_k + M_{k+1} = 6 (u_{k+1} - 2 u_k + u_{k-1}) / h²,
    // M_0 = M_{n-1} = 0, by the Thomas algorithm.
    const Eigen::Index m = n - 2;
    std::vector<double> c(static_cast<std::size_t>(m)), d(static_cast<std::size_t>(m));
    for (Eigen::Index k = 0; k < m; ++k) {
      const double rhs = 6.0 * (u[k + 2] - 2.0 * u[k + 1] + u[k]) / (h_ * h_);
      const double denom = 4.0 - (k > 0 ? c[k - 1] : 0.0);
      c[k] = 1.0 / denom;
      d[k] = (rhs - (k > 0 ? d[k - 1] : 0.0)) / denom;
    }
    for (Eigen::Index k = m - 1; k >= 0; --k) {
      m_[k + 1] = d[k] - c[k] * (k + 1 < m ? m_[k + 2] : 0.0);
    }
  }

  // With a zero-order hold the caller sets the held sample for each interval.
  void set_held(double u) { held_ = u; }

  double operator()(double t) const {
    if (mode_ == InputReconstruction::kZeroOrderHold) return held_;
    const Eigen::Index n = u_.size();
    double s = t / h_;
    if (s <= 0.0) return u_[0];
    if (s >= static_cast<double>(n - 1)) return u_[n - 1];
    const Eigen::Index k = static_cast<Eigen::Index>(s);
    const double a = s - k, b = 1.0 - a;
    return b * u_[k] + a * u_[k + 1] +
           h_ * h_ / 6.0 * ((b * b * b - b) * m_[k] + (a * a * a - a) * m_[k + 1]);
  }

 private:
  const Eigen::VectorXd& u_;
  double h_;
  InputReconstruction mode_;
  Eigen::VectorXd m_;
  double held_ = 0.0;
};

class PaperOde final : public OdeSystem {
 public:
  explicit PaperOde(const Input& input) : input_(input) {}
  int size() const override { return 4; }
  bool Rhs(double t, const double* z, double* dz) override {
    const double u = input_(t);
    dz[0] = z[1];
    dz[1] = u - kC1 * z[1] - kW1 * kW1 * z[0];
    dz[2] = z[3];
    dz[3] = u - kC2 * z[3] - kW2 * kW2 * z[2];
    return true;
  }
  bool Jacobian(double, const double*, double* jac) override {
    auto J = [jac](int r, int c) -> double& { return jac[r + 4 * c]; };
    J(0, 1) = 1.0;
    J(1, 0) = -kW1 * kW1;
    J(1, 1) = -kC1;
    J(2, 3) = 1.0;
    J(3, 2) = -kW2 * kW2;
    J(3, 3) = -kC2;
    return true;
  }

 private:
  const Input& input_;
};

PaperPlantConfig Validated(PaperPlantConfig c) {
  std::string error;
  if (!c.Validate(&error)) throw std::invalid_argument("paper plant config: " + error);
  return c;
}

}  // namespace

bool PaperPlantConfig::Validate(std::string* error) const {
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
  if (!std::isfinite(output_gain)) return fail("output_gain must be finite");
  if (!(noise_std >= 0 && std::isfinite(noise_std))) return fail("noise_std must be >= 0");
  if (!(relative_tolerance >= 1e-13 && relative_tolerance <= 1e-3)) {
    return fail("relative_tolerance must be in [1e-13, 1e-3]");
  }
  return true;
}

PaperPlant::PaperPlant(PaperPlantConfig config) : config_(Validated(std::move(config))) {}

std::complex<double> PaperPlant::LinearResponse(double frequency_hz) {
  const std::complex<double> s(0.0, 2.0 * std::numbers::pi * frequency_hz);
  return 1.0 / (s * s + kC1 * s + kW1 * kW1) + 1.0 / (s * s + kC2 * s + kW2 * kW2);
}

PlantResponse PaperPlant::Play(const Eigen::VectorXd& drive, double sample_rate_hz,
                               const PlayOptions& options) {
  RequireSafeDrive(drive, sample_rate_hz, config_.sample_rate_hz, config_.limits);
  Input input(drive, sample_rate_hz, config_.input);
  PaperOde ode(input);
  CvodeOptions solver_options;
  solver_options.relative_tolerance = config_.relative_tolerance;
  // States are about 1e-5 (z) and 1e-2 (z'); resolve them far below the 5e-7 steady state.
  solver_options.absolute_tolerance.resize(4);
  solver_options.absolute_tolerance << 1e-16, 1e-13, 1e-16, 1e-13;
  solver_options.max_steps = 100000;
  CvodeSolver solver(ode, solver_options);
  const bool hold = config_.input == InputReconstruction::kZeroOrderHold;
  GaussianNoise noise(MixSeed(config_.seed, options.noise_stream), config_.noise_std);

  PlantResponse out;
  const Eigen::Index n = drive.size();
  out.displacement_m.resize(n);
  const double h = 1.0 / sample_rate_hz;
  Eigen::Vector4d z = Eigen::Vector4d::Zero();
  solver.Restart(0.0, z);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (k > 0) {
      if (hold) {
        input.set_held(drive[k - 1]);
        solver.Restart(static_cast<double>(k - 1) * h, solver.state());
      }
      z = solver.AdvanceTo(static_cast<double>(k) * h);
    }
    const double w = z[0] + z[2];
    out.displacement_m[k] = config_.output_gain * w * w * w + noise.Next();
  }
  return out;
}

}  // namespace rigloop::rig_sim
