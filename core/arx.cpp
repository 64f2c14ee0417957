// ARX by QR least squares, IV4, and ARX order selection (see polynomial_estimation.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>
#include <Eigen/QR>

#include "core/block_least_squares.hpp"
#include "core/iv4_start.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_filter.hpp"

namespace rigloop::core {
namespace {

constexpr Eigen::Index kBlock = 1024;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void RequireArxOrders(const IoData& data, const PolynomialOrders& orders, const char* method) {
  if (data.ny() != 1) {
    throw std::invalid_argument(std::string(method) + " needs one output channel, data has " +
                                std::to_string(data.ny()));
  }
  orders.Validate(static_cast<int>(data.nu()), data.samples());
  if (orders.nc != 0 || orders.nd != 0 ||
      std::any_of(orders.nf.begin(), orders.nf.end(), [](int v) { return v != 0; })) {
    throw std::invalid_argument(std::string(method) + " takes ARX orders only (nc = nd = nf = 0)");
  }
  data.RequireExcitation();
}

// Regressor columns of the ARX equation y = phi^T theta + e over signals y and u_i:
// -y(t-1..na), u_i(t-nk_i .. t-nk_i-nb_i+1).
std::vector<LaggedColumn> ArxColumns(const PolynomialOrders& orders, const double* y,
                                     const std::vector<const double*>& u) {
  std::vector<LaggedColumn> cols;
  for (int k = 1; k <= orders.na; ++k) cols.push_back({y, k, -1.0});
  for (int i = 0; i < orders.nu(); ++i) {
    for (int k = 0; k < orders.nb[i]; ++k) cols.push_back({u[i], orders.nk[i] + k, 1.0});
  }
  return cols;
}

std::vector<const double*> InputPointers(const Eigen::MatrixXd& u) {
  std::vector<const double*> p;
  for (Eigen::Index i = 0; i < u.cols(); ++i) p.push_back(u.col(i).data());
  return p;
}

PolynomialModel ArxModel(const PolynomialOrders& orders, const Eigen::VectorXd& theta,
                         double ts) {
  Eigen::VectorXd a = Eigen::VectorXd::Ones(orders.na + 1);
  a.tail(orders.na) = theta.head(orders.na);
  std::vector<Eigen::VectorXd> b;
  std::vector<Eigen::VectorXd> f;
  Eigen::Index k = orders.na;
  for (int i = 0; i < orders.nu(); ++i) {
    b.push_back(theta.segment(k, orders.nb[i]));
    f.push_back(Eigen::VectorXd::Ones(1));
    k += orders.nb[i];
  }
  return PolynomialModel(a, b, Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1), f, orders.nk,
                         ts);
}

// Equation error A y - sum B_i u_i, zero initial conditions.
Eigen::VectorXd EquationError(const PolynomialModel& m, const Eigen::VectorXd& y,
                              const Eigen::MatrixXd& u) {
  Eigen::VectorXd v = Filter(m.a(), Eigen::VectorXd::Ones(1), y);
  for (int i = 0; i < m.nu(); ++i) {
    v -= Filter(m.b(i), Eigen::VectorXd::Ones(1), u.col(i), m.nk(i));
  }
  return v;
}

struct IvSolution {
  Eigen::VectorXd theta;
  Eigen::MatrixXd covariance_unscaled;  // M^-1 Z M^-T
  bool singular = false;
};

// theta = (sum zeta phi^T)^-1 sum zeta y over t in [t0, t1), in blocks.
IvSolution InstrumentalVariables(const std::vector<LaggedColumn>& phi_cols,
                                 const std::vector<LaggedColumn>& zeta_cols, const double* y,
                                 Eigen::Index t0, Eigen::Index t1) {
  const Eigen::Index p = static_cast<Eigen::Index>(phi_cols.size());
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd zz = Eigen::MatrixXd::Zero(p, p);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(p);
  Eigen::MatrixXd phi(kBlock, p);
  Eigen::MatrixXd zeta(kBlock, p);
  for (Eigen::Index t = t0; t < t1; t += kBlock) {
    const Eigen::Index rows = std::min(kBlock, t1 - t);
    FillLaggedBlock(phi_cols, t, rows, phi);
    FillLaggedBlock(zeta_cols, t, rows, zeta);
    const auto zb = zeta.topRows(rows);
    m.noalias() += zb.transpose() * phi.topRows(rows);
    zz.noalias() += zb.transpose() * zb;
    r.noalias() += zb.transpose() * Eigen::Map<const Eigen::VectorXd>(y + t, rows);
  }
  IvSolution s;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
  lu.setThreshold(1e-12);
  if (lu.rank() < p) {
    s.singular = true;
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(m);
    s.theta = cod.solve(r);
    const Eigen::MatrixXd pinv = cod.pseudoInverse();
    s.covariance_unscaled = pinv * zz * pinv.transpose();
    return s;
  }
  s.theta = lu.solve(r);
  const Eigen::MatrixXd minv = lu.inverse();
  s.covariance_unscaled = minv * zz * minv.transpose();
  return s;
}

// IvSolution::theta for a start: M = sum zeta phi^T and r = sum zeta y from the lagged
// correlations of the joint column list [phi zeta] (LaggedGram), no covariance.
Eigen::VectorXd StartInstrumentalVariables(const std::vector<LaggedColumn>& phi_cols,
                                           const std::vector<LaggedColumn>& zeta_cols,
                                           const double* y, Eigen::Index t0, Eigen::Index t1) {
  const Eigen::Index p = static_cast<Eigen::Index>(phi_cols.size());
  std::vector<LaggedColumn> cols = phi_cols;
  cols.insert(cols.end(), zeta_cols.begin(), zeta_cols.end());
  Eigen::MatrixXd gram;
  Eigen::VectorXd cross;
  LaggedGram(cols, y, t0, t1, gram, cross);
  const Eigen::MatrixXd m = gram.bottomLeftCorner(p, p);
  const Eigen::VectorXd r = cross.tail(p);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
  lu.setThreshold(1e-12);
  if (lu.rank() < p) return Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(m).solve(r);
  return lu.solve(r);
}

}  // namespace

PolynomialModel Iv4Start(const IoData& data, const PolynomialOrders& orders) {
  const Eigen::Index n = data.samples();
  const Eigen::Index t0 = orders.MaxLag();
  const Eigen::VectorXd y = data.outputs().col(0);
  const Eigen::MatrixXd& u = data.inputs();
  const auto u_ptr = InputPointers(u);
  const Eigen::VectorXd arx =
      StartLeastSquares(ArxColumns(orders, y.data(), u_ptr), y.data(), t0, n);
  const PolynomialModel m1 = ArxModel(orders, arx, data.ts());
  if (orders.na == 0) return m1;  // FIR: least squares is already consistent

  auto simulate_stable = [&](const PolynomialModel& m) {
    const Eigen::VectorXd a = ReflectIntoUnitCircle(m.a(), 1e-6);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < m.nu(); ++i) x += Filter(m.b(i), a, u.col(i), m.nk(i));
    return x;
  };
  const Eigen::VectorXd x1 = simulate_stable(m1);
  const PolynomialModel m2 =
      ArxModel(orders,
               StartInstrumentalVariables(ArxColumns(orders, y.data(), u_ptr),
                                          ArxColumns(orders, x1.data(), u_ptr), y.data(), t0, n),
               data.ts());

  const Eigen::VectorXd w = EquationError(m2, y, u);
  int nl = orders.na;
  for (int v : orders.nb) nl += v;
  nl = static_cast<int>(std::min<Eigen::Index>(nl, (n - t0) / 4));
  std::vector<LaggedColumn> ar_cols;
  for (int k = 1; k <= nl; ++k) ar_cols.push_back({w.data(), k, -1.0});
  Eigen::VectorXd l = Eigen::VectorXd::Ones(nl + 1);
  l.tail(nl) = StartLeastSquares(ar_cols, w.data(), t0 + nl, n);

  const Eigen::VectorXd x2 = simulate_stable(m2);
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
  const Eigen::VectorXd yf = Filter(l, one, y);
  const Eigen::VectorXd xf = Filter(l, one, x2);
  Eigen::MatrixXd uf(n, u.cols());
  for (Eigen::Index i = 0; i < u.cols(); ++i) uf.col(i) = Filter(l, one, u.col(i));
  const auto uf_ptr = InputPointers(uf);
  return ArxModel(
      orders,
      StartInstrumentalVariables(ArxColumns(orders, yf.data(), uf_ptr),
                                 ArxColumns(orders, xf.data(), uf_ptr), yf.data(), t0 + nl, n),
      data.ts());
}

PolynomialEstimate EstimateArx(const IoData& data, const PolynomialOrders& orders) {
  const auto start = std::chrono::steady_clock::now();
  RequireArxOrders(data, orders, "ARX");
  const Eigen::Index n = data.samples();
  const Eigen::Index t0 = orders.MaxLag();
  const Eigen::VectorXd& y = data.outputs().col(0);
  const auto cols = ArxColumns(orders, data.outputs().col(0).data(), InputPointers(data.inputs()));
  QrLeastSquares::Solution sol = LaggedLeastSquares(cols, y.data(), t0, n);
  const Eigen::Index rows = n - t0;
  const Eigen::Index d = orders.NumParameters();
  PolynomialModel model = ArxModel(orders, sol.theta, data.ts());
  const double lambda = sol.residual_sum_squares / static_cast<double>(std::max<Eigen::Index>(rows - d, 1));
  model.set_noise_variance(lambda);
  model.set_parameter_covariance(lambda * sol.unscaled_covariance);
  PolynomialEstimate est{std::move(model), {}};
  est.summary.method = "ARX (QR least squares)";
  est.summary.status =
      sol.rank_deficient ? EstimationStatus::kIllConditioned : EstimationStatus::kConverged;
  est.summary.message = sol.rank_deficient ? "regressor matrix is rank deficient" : "";
  est.summary.loss = sol.residual_sum_squares / static_cast<double>(rows);
  est.summary.initial_loss = est.summary.loss;
  est.summary.wall_s = Seconds(start);
  return est;
}

PolynomialEstimate EstimateIv4(const IoData& data, const PolynomialOrders& orders) {
  const auto start = std::chrono::steady_clock::now();
  RequireArxOrders(data, orders, "IV4");
  PolynomialEstimate arx = EstimateArx(data, orders);
  if (orders.na == 0) {  // FIR: least squares is already consistent
    arx.summary.method = "IV4 (FIR: least squares)";
    arx.summary.wall_s = Seconds(start);
    return arx;
  }
  const Eigen::Index n = data.samples();
  const Eigen::Index t0 = orders.MaxLag();
  const Eigen::VectorXd y = data.outputs().col(0);
  const Eigen::MatrixXd& u = data.inputs();
  const auto u_ptr = InputPointers(u);

  // Stage 2: instruments from the noise-free simulation of the ARX model.
  auto simulate_stable = [&](const PolynomialModel& m) {
    const Eigen::VectorXd a = ReflectIntoUnitCircle(m.a(), 1e-6);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < m.nu(); ++i) x += Filter(m.b(i), a, u.col(i), m.nk(i));
    return x;
  };
  const Eigen::VectorXd x1 = simulate_stable(arx.model);
  IvSolution iv2 = InstrumentalVariables(ArxColumns(orders, y.data(), u_ptr),
                                         ArxColumns(orders, x1.data(), u_ptr), y.data(), t0, n);
  const PolynomialModel m2 = ArxModel(orders, iv2.theta, data.ts());

  // Stage 3: an AR model L of the equation error, of order na + sum(nb).
  const Eigen::VectorXd w = EquationError(m2, y, u);
  int nl = orders.na;
  for (int v : orders.nb) nl += v;
  nl = static_cast<int>(std::min<Eigen::Index>(nl, (n - t0) / 4));
  std::vector<LaggedColumn> ar_cols;
  for (int k = 1; k <= nl; ++k) ar_cols.push_back({w.data(), k, -1.0});
  const auto ar = LaggedLeastSquares(ar_cols, w.data(), t0 + nl, n);
  Eigen::VectorXd l = Eigen::VectorXd::Ones(nl + 1);
  l.tail(nl) = ar.theta;

  // Stage 4: instruments from the IV model, everything prefiltered by L.
  const Eigen::VectorXd x2 = simulate_stable(m2);
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
  const Eigen::VectorXd yf = Filter(l, one, y);
  const Eigen::VectorXd xf = Filter(l, one, x2);
  Eigen::MatrixXd uf(n, u.cols());
  for (Eigen::Index i = 0; i < u.cols(); ++i) uf.col(i) = Filter(l, one, u.col(i));
  const auto uf_ptr = InputPointers(uf);
  IvSolution iv4 = InstrumentalVariables(ArxColumns(orders, yf.data(), uf_ptr),
                                         ArxColumns(orders, xf.data(), uf_ptr), yf.data(),
                                         t0 + nl, n);
  PolynomialModel model = ArxModel(orders, iv4.theta, data.ts());
  const Eigen::VectorXd e = EquationError(model, y, u);
  const Eigen::Index rows = n - t0;
  const double sse = e.tail(rows).squaredNorm();
  const Eigen::VectorXd ef = Filter(l, one, e);
  const Eigen::Index d = orders.NumParameters();
  const double lambda_f =
      ef.tail(n - t0 - nl).squaredNorm() / static_cast<double>(std::max<Eigen::Index>(n - t0 - nl - d, 1));
  model.set_noise_variance(sse / static_cast<double>(std::max<Eigen::Index>(rows - d, 1)));
  model.set_parameter_covariance(lambda_f * iv4.covariance_unscaled);
  PolynomialEstimate est{std::move(model), {}};
  est.summary.method = "IV4 (four-stage instrumental variables)";
  est.summary.status = (iv2.singular || iv4.singular) ? EstimationStatus::kIllConditioned
                                                      : EstimationStatus::kConverged;
  est.summary.message = est.summary.status == EstimationStatus::kIllConditioned
                            ? "instrument correlation matrix is singular"
                            : "";
  est.summary.loss = sse / static_cast<double>(rows);
  est.summary.initial_loss = arx.summary.loss;
  est.summary.wall_s = Seconds(start);
  return est;
}

std::vector<ArxCandidate> ArxStructureSearch(const IoData& estimation, const IoData& validation,
                                             int na_min, int na_max, int nb_min, int nb_max,
                                             int nk_min, int nk_max) {
  if (na_min < 0 || nb_min < 1 || nk_min < 0 || na_max < na_min || nb_max < nb_min ||
      nk_max < nk_min) {
    throw std::invalid_argument("ARX order grid needs 0 <= na_min <= na_max, 1 <= nb_min <= "
                                "nb_max and 0 <= nk_min <= nk_max");
  }
  if (estimation.nu() != 1 || validation.nu() != 1) {
    throw std::invalid_argument("ARX order search takes single-input data");
  }
  const int max_lag = std::max(na_max, nk_max + nb_max - 1);
  if (validation.samples() <= max_lag + 1) {
    throw std::invalid_argument("validation data too short for the ARX order grid");
  }
  std::vector<ArxCandidate> out;
  const Eigen::VectorXd yv = validation.outputs().col(0);
  for (int na = na_min; na <= na_max; ++na) {
    for (int nb = nb_min; nb <= nb_max; ++nb) {
      for (int nk = nk_min; nk <= nk_max; ++nk) {
        const PolynomialOrders orders = PolynomialOrders::Arx(na, nb, nk);
        const PolynomialEstimate est = EstimateArx(estimation, orders);
        const Eigen::VectorXd e = est.model.Residuals(yv, validation.inputs());
        ArxCandidate c;
        c.na = na;
        c.nb = nb;
        c.nk = nk;
        c.parameters = orders.NumParameters();
        c.validation_loss = e.tail(yv.size() - max_lag).squaredNorm() /
                            static_cast<double>(yv.size() - max_lag);
        out.push_back(c);
      }
    }
  }
  return out;
}

ArxCandidate SelectArxStructure(const std::vector<ArxCandidate>& candidates,
                                Eigen::Index validation_samples, OrderCriterion criterion) {
  if (candidates.empty() || validation_samples < 1) {
    throw std::invalid_argument("order selection needs candidates and validation_samples >= 1");
  }
  const double n = static_cast<double>(validation_samples);
  auto score = [&](const ArxCandidate& c) {
    const double d = static_cast<double>(c.parameters);
    switch (criterion) {
      case OrderCriterion::kAic:
        return c.validation_loss * (1.0 + 2.0 * d / n);
      case OrderCriterion::kMdl:
        return c.validation_loss * (1.0 + d * std::log(n) / n);
      case OrderCriterion::kValidationLoss:
        break;
    }
    return c.validation_loss;
  };
  return *std::min_element(candidates.begin(), candidates.end(),
                           [&](const ArxCandidate& x, const ArxCandidate& y) {
                             return score(x) < score(y);
                           });
}

}  // namespace rigloop::core
