#include "core/static_nonlinearity.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace rigloop::core {
namespace {

Eigen::Index ExpectedParameters(const NonlinearitySpec& spec) {
  switch (spec.kind) {
    case NonlinearityKind::kNone: return 0;
    case NonlinearityKind::kSaturation:
    case NonlinearityKind::kDeadZone: return 2;
    case NonlinearityKind::kPiecewiseLinear: return 2 + 2 * spec.units;
    case NonlinearityKind::kPolynomial: return spec.units + 1;
    case NonlinearityKind::kSigmoid: return 2 + 3 * spec.units;
  }
  return 0;
}

// prefix + i, built by appending (GCC 12 warns falsely on "c" + std::to_string(i)).
std::string Indexed(const char* prefix, int i) {
  std::string s(prefix);
  s.append(std::to_string(i));
  return s;
}

double Logistic(double z) { return 1.0 / (1.0 + std::exp(-z)); }

double Quantile(Eigen::VectorXd x, double p) {
  std::sort(x.data(), x.data() + x.size());
  const double pos = p * static_cast<double>(x.size() - 1);
  const auto i = static_cast<Eigen::Index>(std::floor(pos));
  const Eigen::Index j = std::min<Eigen::Index>(i + 1, x.size() - 1);
  return x(i) + (pos - static_cast<double>(i)) * (x(j) - x(i));
}

}  // namespace

NonlinearitySpec ParseNonlinearity(std::string_view text) {
  const auto bad = [&]() {
    return std::invalid_argument("unknown nonlinearity '" + std::string(text) +
                                 "' (use none, sat, deadzone, pwl:K, poly:K or sigmoid:K)");
  };
  if (text == "none") return {NonlinearityKind::kNone, 0};
  if (text == "sat" || text == "saturation") return {NonlinearityKind::kSaturation, 0};
  if (text == "deadzone") return {NonlinearityKind::kDeadZone, 0};
  const std::size_t colon = text.find(':');
  if (colon == std::string_view::npos) throw bad();
  const std::string_view name = text.substr(0, colon);
  const std::string_view count = text.substr(colon + 1);
  int k = 0;
  const auto [ptr, ec] = std::from_chars(count.data(), count.data() + count.size(), k);
  if (ec != std::errc() || ptr != count.data() + count.size() || k < 1 || k > 50) throw bad();
  if (name == "pwl") return {NonlinearityKind::kPiecewiseLinear, k};
  if (name == "poly") return {NonlinearityKind::kPolynomial, k};
  if (name == "sigmoid") return {NonlinearityKind::kSigmoid, k};
  throw bad();
}

std::string ToString(const NonlinearitySpec& spec) {
  switch (spec.kind) {
    case NonlinearityKind::kNone: return "none";
    case NonlinearityKind::kSaturation: return "sat";
    case NonlinearityKind::kDeadZone: return "deadzone";
    case NonlinearityKind::kPiecewiseLinear: return "pwl:" + std::to_string(spec.units);
    case NonlinearityKind::kPolynomial: return "poly:" + std::to_string(spec.units);
    case NonlinearityKind::kSigmoid: return "sigmoid:" + std::to_string(spec.units);
  }
  return "?";
}

StaticNonlinearity::StaticNonlinearity(NonlinearitySpec spec, Eigen::VectorXd theta,
                                       double scale)
    : spec_(spec), scale_(scale) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw std::invalid_argument("nonlinearity: scale " + std::to_string(scale) +
                                " is not positive");
  }
  set_theta(theta);
}

void StaticNonlinearity::set_theta(const Eigen::VectorXd& theta) {
  if (theta.size() != ExpectedParameters(spec_)) {
    throw std::invalid_argument("nonlinearity " + ToString(spec_) + ": " +
                                std::to_string(theta.size()) + " parameters given, expected " +
                                std::to_string(ExpectedParameters(spec_)));
  }
  theta_ = theta;
}

StaticNonlinearity StaticNonlinearity::Initial(NonlinearitySpec spec, const Eigen::VectorXd& x,
                                               double lo, double hi) {
  const int k = spec.units;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(ExpectedParameters(spec));
  const double xmin = x.minCoeff(), xmax = x.maxCoeff();
  const double span = std::max(xmax - xmin, 1e-300);
  double scale = 1.0;
  switch (spec.kind) {
    case NonlinearityKind::kNone: break;
    case NonlinearityKind::kSaturation:
    case NonlinearityKind::kDeadZone:
      theta << lo, hi;
      break;
    case NonlinearityKind::kPiecewiseLinear:
      theta(1) = 1.0;
      for (int i = 0; i < k; ++i) {
        theta(2 + k + i) = Quantile(x, (i + 1.0) / (k + 1.0));
      }
      break;
    case NonlinearityKind::kPolynomial:
      scale = std::max(std::abs(xmin), std::abs(xmax));
      if (!(scale > 0.0)) scale = 1.0;
      if (k >= 1) theta(1) = scale;
      break;
    case NonlinearityKind::kSigmoid:
      theta(1) = 1.0;
      for (int i = 0; i < k; ++i) {
        // Units centred on quantiles, slopes so that each spans about a K-th of the range.
        const double centre = Quantile(x, (i + 0.5) / k);
        const double w = 4.0 * k / span;
        theta(2 + 3 * i) = 0.0;
        theta(3 + 3 * i) = w;
        theta(4 + 3 * i) = -w * centre;
      }
      break;
  }
  return StaticNonlinearity(spec, theta, scale);
}

std::vector<std::string> StaticNonlinearity::ParameterNames() const {
  std::vector<std::string> names;
  const int k = spec_.units;
  switch (spec_.kind) {
    case NonlinearityKind::kNone: break;
    case NonlinearityKind::kSaturation:
    case NonlinearityKind::kDeadZone:
      names = {"lower", "upper"};
      break;
    case NonlinearityKind::kPiecewiseLinear:
      names = {"a0", "a1"};
      for (int i = 1; i <= k; ++i) names.push_back(Indexed("c", i));
      for (int i = 1; i <= k; ++i) names.push_back(Indexed("breakpoint", i));
      break;
    case NonlinearityKind::kPolynomial:
      for (int i = 0; i <= k; ++i) names.push_back(Indexed("p", i));
      break;
    case NonlinearityKind::kSigmoid:
      names = {"a0", "a1"};
      for (int i = 1; i <= k; ++i) {
        names.push_back(Indexed("c", i));
        names.push_back(Indexed("w", i));
        names.push_back(Indexed("b", i));
      }
      break;
  }
  return names;
}

Eigen::VectorXd StaticNonlinearity::Evaluate(const Eigen::VectorXd& x) const {
  const int k = spec_.units;
  Eigen::VectorXd f(x.size());
  switch (spec_.kind) {
    case NonlinearityKind::kNone:
      return x;
    case NonlinearityKind::kSaturation:
      return x.cwiseMax(theta_(0)).cwiseMin(theta_(1));
    case NonlinearityKind::kDeadZone:
      for (Eigen::Index t = 0; t < x.size(); ++t) {
        const double v = x(t);
        f(t) = v < theta_(0) ? v - theta_(0) : (v > theta_(1) ? v - theta_(1) : 0.0);
      }
      return f;
    case NonlinearityKind::kPiecewiseLinear:
      f = (theta_(0) + theta_(1) * x.array()).matrix();
      for (int i = 0; i < k; ++i) {
        f.array() += theta_(2 + i) * (x.array() - theta_(2 + k + i)).max(0.0);
      }
      return f;
    case NonlinearityKind::kPolynomial: {
      const Eigen::ArrayXd xs = x.array() / scale_;
      Eigen::ArrayXd acc = Eigen::ArrayXd::Constant(x.size(), theta_(k));
      for (int j = k - 1; j >= 0; --j) acc = acc * xs + theta_(j);
      return acc.matrix();
    }
    case NonlinearityKind::kSigmoid:
      f = (theta_(0) + theta_(1) * x.array()).matrix();
      for (int i = 0; i < k; ++i) {
        const double c = theta_(2 + 3 * i), w = theta_(3 + 3 * i), b = theta_(4 + 3 * i);
        f.array() += c * (1.0 / (1.0 + (-(w * x.array() + b)).exp()));
      }
      return f;
  }
  return x;
}

Eigen::VectorXd StaticNonlinearity::Slope(const Eigen::VectorXd& x) const {
  const int k = spec_.units;
  Eigen::VectorXd s(x.size());
  switch (spec_.kind) {
    case NonlinearityKind::kNone:
      return Eigen::VectorXd::Ones(x.size());
    case NonlinearityKind::kSaturation:
      return ((x.array() > theta_(0)) && (x.array() < theta_(1))).cast<double>().matrix();
    case NonlinearityKind::kDeadZone:
      return ((x.array() < theta_(0)) || (x.array() > theta_(1))).cast<double>().matrix();
    case NonlinearityKind::kPiecewiseLinear:
      s.setConstant(theta_(1));
      for (int i = 0; i < k; ++i) {
        s.array() += theta_(2 + i) * (x.array() > theta_(2 + k + i)).cast<double>();
      }
      return s;
    case NonlinearityKind::kPolynomial: {
      const Eigen::ArrayXd xs = x.array() / scale_;
      Eigen::ArrayXd acc = Eigen::ArrayXd::Constant(x.size(), k * theta_(k));
      for (int j = k - 1; j >= 1; --j) acc = acc * xs + j * theta_(j);
      return (acc / scale_).matrix();
    }
    case NonlinearityKind::kSigmoid:
      s.setConstant(theta_(1));
      for (Eigen::Index t = 0; t < x.size(); ++t) {
        for (int i = 0; i < k; ++i) {
          const double c = theta_(2 + 3 * i), w = theta_(3 + 3 * i), b = theta_(4 + 3 * i);
          const double sg = Logistic(w * x(t) + b);
          s(t) += c * w * sg * (1.0 - sg);
        }
      }
      return s;
  }
  return Eigen::VectorXd::Ones(x.size());
}

Eigen::MatrixXd StaticNonlinearity::ParameterJacobian(const Eigen::VectorXd& x) const {
  const int k = spec_.units;
  Eigen::MatrixXd j(x.size(), parameters());
  switch (spec_.kind) {
    case NonlinearityKind::kNone:
      break;
    case NonlinearityKind::kSaturation:
      j.col(0) = (x.array() < theta_(0)).cast<double>().matrix();
      j.col(1) = (x.array() > theta_(1)).cast<double>().matrix();
      break;
    case NonlinearityKind::kDeadZone:
      j.col(0) = -(x.array() < theta_(0)).cast<double>().matrix();
      j.col(1) = -(x.array() > theta_(1)).cast<double>().matrix();
      break;
    case NonlinearityKind::kPiecewiseLinear:
      j.col(0).setOnes();
      j.col(1) = x;
      for (int i = 0; i < k; ++i) {
        const double beta = theta_(2 + k + i);
        j.col(2 + i) = (x.array() - beta).max(0.0).matrix();
        j.col(2 + k + i) = -theta_(2 + i) * (x.array() > beta).cast<double>().matrix();
      }
      break;
    case NonlinearityKind::kPolynomial: {
      const Eigen::ArrayXd xs = x.array() / scale_;
      Eigen::ArrayXd pw = Eigen::ArrayXd::Ones(x.size());
      for (int p = 0; p <= k; ++p) {
        j.col(p) = pw.matrix();
        pw *= xs;
      }
      break;
    }
    case NonlinearityKind::kSigmoid:
      j.col(0).setOnes();
      j.col(1) = x;
      for (int i = 0; i < k; ++i) {
        const double c = theta_(2 + 3 * i), w = theta_(3 + 3 * i), b = theta_(4 + 3 * i);
        const Eigen::ArrayXd sg = 1.0 / (1.0 + (-(w * x.array() + b)).exp());
        const Eigen::ArrayXd ds = c * sg * (1.0 - sg);
        j.col(2 + 3 * i) = sg.matrix();
        j.col(3 + 3 * i) = (ds * x.array()).matrix();
        j.col(4 + 3 * i) = ds.matrix();
      }
      break;
  }
  return j;
}

bool StaticNonlinearity::FitLinearParameters(const Eigen::VectorXd& x,
                                             const Eigen::VectorXd& target) {
  const int k = spec_.units;
  std::vector<Eigen::Index> linear;
  switch (spec_.kind) {
    case NonlinearityKind::kNone:
    case NonlinearityKind::kSaturation:
    case NonlinearityKind::kDeadZone:
      return false;
    case NonlinearityKind::kPiecewiseLinear:
      for (Eigen::Index i = 0; i < 2 + k; ++i) linear.push_back(i);
      break;
    case NonlinearityKind::kPolynomial:
      for (Eigen::Index i = 0; i <= k; ++i) linear.push_back(i);
      break;
    case NonlinearityKind::kSigmoid:
      linear = {0, 1};
      for (int i = 0; i < k; ++i) linear.push_back(2 + 3 * i);
      break;
  }
  const Eigen::MatrixXd jac = ParameterJacobian(x);
  Eigen::MatrixXd phi(x.size(), static_cast<Eigen::Index>(linear.size()));
  for (std::size_t i = 0; i < linear.size(); ++i) {
    phi.col(static_cast<Eigen::Index>(i)) = jac.col(linear[i]);
  }
  const Eigen::VectorXd coef = phi.colPivHouseholderQr().solve(target);
  if (!coef.allFinite()) return false;
  for (std::size_t i = 0; i < linear.size(); ++i) {
    theta_(linear[i]) = coef(static_cast<Eigen::Index>(i));
  }
  return true;
}

}  // namespace rigloop::core
