#include "core/polynomial_model.hpp"

#include <cmath>
#include <complex>
#include <stdexcept>
#include <utility>

#include <Eigen/QR>

#include "core/polynomial_filter.hpp"

namespace rigloop::core {
namespace {

void RequireMonic(const Eigen::VectorXd& p, const std::string& name) {
  if (p.size() == 0 || std::abs(p(0) - 1.0) > 1e-12) {
    throw std::invalid_argument("polynomial " + name + " must be monic (leading coefficient 1)");
  }
  if (!p.allFinite()) throw std::invalid_argument("polynomial " + name + " is not finite");
}

Eigen::VectorXd One() { return Eigen::VectorXd::Ones(1); }

// r minus its least-squares fit by the free responses q^-j / den (j = 0..count-1) of each
// denominator in `dens`. The columns are shifted copies of one impulse response, truncated where
// it has decayed, so the work is O(N count) however long the record.
Eigen::VectorXd RemoveTransient(const Eigen::VectorXd& r,
                                const std::vector<std::pair<Eigen::VectorXd, int>>& dens) {
  const Eigen::Index n = r.size();
  int m = 0;
  for (const auto& d : dens) m += d.second;
  if (m == 0 || n == 0) return r;
  std::vector<Eigen::VectorXd> responses;
  Eigen::Index rows = 0;
  for (const auto& [den, count] : dens) {
    Eigen::VectorXd h = ImpulseResponse(One(), den, n);
    const double peak = h.cwiseAbs().maxCoeff();
    Eigen::Index last = n - 1;
    while (last > 0 && std::abs(h(last)) <= 1e-13 * peak) --last;
    rows = std::max(rows, std::min<Eigen::Index>(n, last + 1 + count));
    responses.push_back(std::move(h));
  }
  Eigen::MatrixXd psi = Eigen::MatrixXd::Zero(rows, m);
  Eigen::Index col = 0;
  for (std::size_t k = 0; k < dens.size(); ++k) {
    for (int j = 0; j < dens[k].second; ++j, ++col) {
      if (j < rows) psi.col(col).tail(rows - j) = responses[k].head(rows - j);
    }
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(psi);
  qr.setThreshold(1e-10);
  const Eigen::VectorXd x = qr.solve(r.head(rows));
  Eigen::VectorXd out = r;
  out.head(rows) -= psi * x;
  return out;
}

}  // namespace

PolynomialModel::PolynomialModel(Eigen::VectorXd a, std::vector<Eigen::VectorXd> b,
                                 Eigen::VectorXd c, Eigen::VectorXd d,
                                 std::vector<Eigen::VectorXd> f, std::vector<int> nk, double ts)
    : a_(std::move(a)),
      c_(std::move(c)),
      d_(std::move(d)),
      b_(std::move(b)),
      f_(std::move(f)),
      nk_(std::move(nk)),
      ts_(ts) {
  RequireMonic(a_, "A");
  RequireMonic(c_, "C");
  RequireMonic(d_, "D");
  if (b_.size() != f_.size() || b_.size() != nk_.size()) {
    throw std::invalid_argument("B, F and nk must have one entry per input");
  }
  for (std::size_t i = 0; i < b_.size(); ++i) {
    std::string name = std::to_string(i + 1);
    name.insert(0, 1, 'F');
    RequireMonic(f_[i], name);
    if (!b_[i].allFinite()) throw std::invalid_argument("polynomial B is not finite");
    if (nk_[i] < 0) throw std::invalid_argument("input delay nk must be >= 0");
  }
  if (!(ts_ > 0.0)) throw std::invalid_argument("sample period must be positive");
}

PolynomialModel PolynomialModel::Siso(Eigen::VectorXd a, Eigen::VectorXd b, Eigen::VectorXd c,
                                      Eigen::VectorXd d, Eigen::VectorXd f, int nk, double ts) {
  return PolynomialModel(std::move(a), {std::move(b)}, std::move(c), std::move(d),
                         {std::move(f)}, {nk}, ts);
}

void PolynomialModel::set_noise_variance(double lambda) {
  if (!(lambda >= 0.0) || !std::isfinite(lambda)) {
    throw std::invalid_argument("noise variance must be finite and >= 0");
  }
  noise_variance_ = lambda;
}

void PolynomialModel::set_parameter_covariance(Eigen::MatrixXd covariance) {
  if (covariance.size() != 0 &&
      (covariance.rows() != NumParameters() || covariance.cols() != NumParameters())) {
    throw std::invalid_argument("parameter covariance must be " +
                                std::to_string(NumParameters()) + " x " +
                                std::to_string(NumParameters()));
  }
  covariance_ = std::move(covariance);
}

Eigen::Index PolynomialModel::NumParameters() const {
  Eigen::Index n = na() + nc() + nd();
  for (int i = 0; i < nu(); ++i) n += nb(i) + nf(i);
  return n;
}

Eigen::VectorXd PolynomialModel::Parameters() const {
  Eigen::VectorXd theta(NumParameters());
  Eigen::Index k = 0;
  theta.segment(k, na()) = a_.tail(na());
  k += na();
  for (int i = 0; i < nu(); ++i) {
    theta.segment(k, nb(i)) = b_[i];
    k += nb(i);
  }
  theta.segment(k, nc()) = c_.tail(nc());
  k += nc();
  theta.segment(k, nd()) = d_.tail(nd());
  k += nd();
  for (int i = 0; i < nu(); ++i) {
    theta.segment(k, nf(i)) = f_[i].tail(nf(i));
    k += nf(i);
  }
  return theta;
}

PolynomialModel PolynomialModel::WithParameters(const Eigen::VectorXd& theta) const {
  if (theta.size() != NumParameters()) {
    throw std::invalid_argument("expected " + std::to_string(NumParameters()) +
                                " parameters, got " + std::to_string(theta.size()));
  }
  PolynomialModel m = *this;
  m.noise_variance_ = 0.0;
  m.covariance_.resize(0, 0);
  Eigen::Index k = 0;
  m.a_.tail(na()) = theta.segment(k, na());
  k += na();
  for (int i = 0; i < nu(); ++i) {
    m.b_[i] = theta.segment(k, nb(i));
    k += nb(i);
  }
  m.c_.tail(nc()) = theta.segment(k, nc());
  k += nc();
  m.d_.tail(nd()) = theta.segment(k, nd());
  k += nd();
  for (int i = 0; i < nu(); ++i) {
    m.f_[i].tail(nf(i)) = theta.segment(k, nf(i));
    k += nf(i);
  }
  return m;
}

PolynomialStd PolynomialModel::ParameterStd() const {
  PolynomialStd s;
  if (covariance_.size() == 0) return s;
  const Eigen::VectorXd sd = covariance_.diagonal().cwiseMax(0.0).cwiseSqrt();
  auto with_lead = [&](Eigen::Index start, int n) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(n + 1);
    v.tail(n) = sd.segment(start, n);
    return v;
  };
  Eigen::Index k = 0;
  s.a = with_lead(k, na());
  k += na();
  for (int i = 0; i < nu(); ++i) {
    s.b.push_back(sd.segment(k, nb(i)));
    k += nb(i);
  }
  s.c = with_lead(k, nc());
  k += nc();
  s.d = with_lead(k, nd());
  k += nd();
  for (int i = 0; i < nu(); ++i) {
    s.f.push_back(with_lead(k, nf(i)));
    k += nf(i);
  }
  return s;
}

std::string PolynomialModel::StructureName() const {
  bool has_b = false;
  bool has_f = false;
  for (int i = 0; i < nu(); ++i) {
    has_b = has_b || nb(i) > 0;
    has_f = has_f || nf(i) > 0;
  }
  const bool has_a = na() > 0;
  const bool has_c = nc() > 0;
  const bool has_d = nd() > 0;
  if (!has_b) {
    if (has_c) return has_a ? "ARMA" : "MA";
    return "AR";
  }
  if (!has_f) {
    if (!has_c && !has_d) return has_a ? "ARX" : "FIR";
    if (has_c && !has_d && has_a) return "ARMAX";
    if (!has_c && has_d && has_a) return "ARARX";
  } else if (!has_a) {
    if (!has_c && !has_d) return "OE";
    if (has_c || has_d) return "BJ";
  }
  return "PEM";
}

void PolynomialModel::RequireInputs(Eigen::Index cols) const {
  if (cols != nu()) {
    throw std::invalid_argument("model has " + std::to_string(nu()) + " inputs, data has " +
                                std::to_string(cols));
  }
}

Eigen::VectorXd PolynomialModel::Simulate(const Eigen::Ref<const Eigen::MatrixXd>& u) const {
  RequireInputs(u.cols());
  const Eigen::Index n = u.rows();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd w(n);
  Eigen::VectorXd ui(n);
  for (int i = 0; i < nu(); ++i) {
    ui = u.col(i);
    const Eigen::VectorXd den = PolyMultiply(a_, f_[i]);
    FilterRaw(b_[i].data(), nb(i), den.data(), static_cast<int>(den.size()), nk_[i], ui.data(),
              w.data(), n);
    sum += w;
  }
  return sum;
}

Eigen::VectorXd PolynomialModel::Residuals(const Eigen::Ref<const Eigen::VectorXd>& y,
                                           const Eigen::Ref<const Eigen::MatrixXd>& u) const {
  RequireInputs(u.cols());
  if (u.rows() != y.size()) throw std::invalid_argument("input and output lengths differ");
  const Eigen::Index n = y.size();
  // y and the columns of u are contiguous (Ref's inner stride 1): read in place.
  Eigen::VectorXd v(n);
  FilterRaw(a_.data(), static_cast<int>(a_.size()), One().data(), 1, 0, y.data(), v.data(), n);
  Eigen::VectorXd w(n);
  for (int i = 0; i < nu(); ++i) {
    FilterRaw(b_[i].data(), nb(i), f_[i].data(), static_cast<int>(f_[i].size()), nk_[i],
              u.col(i).data(), w.data(), n);
    v -= w;
  }
  Eigen::VectorXd e(n);
  FilterRaw(d_.data(), static_cast<int>(d_.size()), c_.data(), static_cast<int>(c_.size()), 0,
            v.data(), e.data(), n);
  return e;
}

Eigen::VectorXd PolynomialModel::Predict(const Eigen::Ref<const Eigen::VectorXd>& y,
                                         const Eigen::Ref<const Eigen::MatrixXd>& u,
                                         int horizon, InitialState initial_state) const {
  if (horizon < 1) throw std::invalid_argument("prediction horizon must be >= 1");
  if (u.rows() != y.size()) throw std::invalid_argument("input and output lengths differ");
  const Eigen::Index n = y.size();
  const bool estimate = initial_state == InitialState::kEstimate;
  if (horizon >= n) {
    if (!estimate) return Simulate(u);
    // Free responses of every path B_i / (A F_i), up to the order of its difference equation.
    std::vector<std::pair<Eigen::VectorXd, int>> dens;
    for (int i = 0; i < nu(); ++i) {
      const Eigen::VectorXd den = PolyMultiply(a_, f_[i]);
      dens.emplace_back(den, std::max<int>(static_cast<int>(den.size()) - 1, nk_[i] + nb(i) - 1));
    }
    if (nu() == 0) dens.emplace_back(a_, na());
    const Eigen::VectorXd ys = y;
    return ys - RemoveTransient(ys - Simulate(u), dens);
  }
  Eigen::VectorXd e = Residuals(y, u);
  if (estimate) {
    // e = [D A prod F y - D sum B_i prod_{j!=i} F_j u_i] / (C prod F): the unknown past enters
    // as free responses of 1 / (C prod F), up to the order of that difference equation.
    Eigen::VectorXd fprod = One();
    for (int i = 0; i < nu(); ++i) fprod = PolyMultiply(fprod, f_[i]);
    e = RemoveTransient(e, {{PolyMultiply(c_, fprod), PredictorTransientOrder()}});
  }
  if (horizon == 1) return y - e;
  const Eigen::VectorXd h = ImpulseResponse(c_, PolyMultiply(a_, d_), horizon);
  Eigen::VectorXd he(n);
  FilterRaw(h.data(), static_cast<int>(h.size()), One().data(), 1, 0, e.data(), he.data(), n);
  return y - he;
}

int PolynomialModel::PredictorTransientOrder() const {
  int fsum = 0;
  for (int i = 0; i < nu(); ++i) fsum += nf(i);
  int order = std::max(nc() + fsum, nd() + na() + fsum);
  for (int i = 0; i < nu(); ++i) {
    order = std::max(order, nd() + nk_[i] + nb(i) - 1 + fsum - nf(i));
  }
  return order;
}

Eigen::VectorXcd PolynomialModel::FrequencyResponseG(const Eigen::VectorXd& omega,
                                                     int input) const {
  if (input < 0 || input >= nu()) {
    throw std::invalid_argument("input index " + std::to_string(input) + " out of range");
  }
  const Eigen::VectorXcd num = PolyOnUnitCircle(b_[input], omega);
  const Eigen::VectorXcd den = PolyOnUnitCircle(PolyMultiply(a_, f_[input]), omega);
  Eigen::VectorXcd g(omega.size());
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    g(k) = std::polar(1.0, -omega(k) * nk_[input]) * num(k) / den(k);
  }
  return g;
}

Eigen::VectorXcd PolynomialModel::FrequencyResponseH(const Eigen::VectorXd& omega) const {
  return PolyOnUnitCircle(c_, omega).cwiseQuotient(
      PolyOnUnitCircle(PolyMultiply(a_, d_), omega));
}

Eigen::VectorXd PolynomialModel::ImpulseResponseG(Eigen::Index n, int input) const {
  if (input < 0 || input >= nu()) {
    throw std::invalid_argument("input index " + std::to_string(input) + " out of range");
  }
  return ImpulseResponse(b_[input], PolyMultiply(a_, f_[input]), n, nk_[input]);
}

Eigen::VectorXcd PolynomialModel::Poles(int input) const {
  if (input < 0 || input >= nu()) {
    throw std::invalid_argument("input index " + std::to_string(input) + " out of range");
  }
  return PolyRoots(PolyMultiply(a_, f_[input]));
}

Eigen::VectorXcd PolynomialModel::Zeros(int input) const {
  if (input < 0 || input >= nu()) {
    throw std::invalid_argument("input index " + std::to_string(input) + " out of range");
  }
  return PolyRoots(b_[input]);
}

Eigen::VectorXcd PolynomialModel::NoisePoles() const { return PolyRoots(PolyMultiply(a_, d_)); }
Eigen::VectorXcd PolynomialModel::NoiseZeros() const { return PolyRoots(c_); }

bool PolynomialModel::IsStable() const {
  if (MaxRootModulus(PolyMultiply(a_, d_)) >= 1.0) return false;
  for (int i = 0; i < nu(); ++i) {
    if (MaxRootModulus(f_[i]) >= 1.0) return false;
  }
  return true;
}

}  // namespace rigloop::core
