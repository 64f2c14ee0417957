// ARX by QR least squares, IV4, and ARX order selection (see polynomial_estimation.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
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
                                 Eigen::Index t0, Eigen::Index t1, const StopFlag* stop) {
  const Eigen::Index p = static_cast<Eigen::Index>(phi_cols.size());
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd zz = Eigen::MatrixXd::Zero(p, p);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(p);
  Eigen::MatrixXd phi(kBlock, p);
  Eigen::MatrixXd zeta(kBlock, p);
  for (Eigen::Index t = t0; t < t1; t += kBlock) {
    ThrowIfStopped(stop);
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

// theta = (sum zeta phi^T)^-1 sum zeta y for a start, from the Gram matrix and cross vector of
// the joint column list [phi zeta] (LaggedGram), no covariance.
Eigen::VectorXd SolveInstrumental(const Eigen::MatrixXd& gram, const Eigen::VectorXd& cross,
                                  Eigen::Index p) {
  const Eigen::MatrixXd m = gram.bottomLeftCorner(p, p);
  const Eigen::VectorXd r = cross.tail(p);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
  lu.setThreshold(1e-12);
  if (lu.rank() < p) return Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(m).solve(r);
  return lu.solve(r);
}

// The columns of ArxColumns with signals named by number: y as y_signal, u_i as u_signal + i.
std::vector<StreamColumn> ArxStreamColumns(const PolynomialOrders& orders, int y_signal,
                                           int u_signal) {
  std::vector<StreamColumn> cols;
  for (int k = 1; k <= orders.na; ++k) cols.push_back({y_signal, k, -1.0});
  for (int i = 0; i < orders.nu(); ++i) {
    for (int k = 0; k < orders.nb[i]; ++k) cols.push_back({u_signal + i, orders.nk[i] + k, 1.0});
  }
  return cols;
}

std::vector<StreamColumn> Concatenated(std::vector<StreamColumn> a,
                                       const std::vector<StreamColumn>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// x = 0 + sum_i (B_i / A) u_i(t - nk_i), A with its roots reflected into the unit disc: the
// noise-free simulation of EstimateIv4's stages, piece by piece (x and scratch windows of the
// piece, the sums those of the vector expression in the same order).
class StableSimulation {
 public:
  StableSimulation(const PolynomialModel& m, const std::vector<const double*>& u) : u_(u) {
    const Eigen::VectorXd a = ReflectIntoUnitCircle(m.a(), 1e-6);
    for (int i = 0; i < m.nu(); ++i) {
      filters_.emplace_back(m.b(i).data(), static_cast<int>(m.b(i).size()), a.data(),
                            static_cast<int>(a.size()), m.nk(i));
    }
  }
  void Run(Eigen::Index t0, Eigen::Index len, double* x, double* scratch) {
    if (filters_.empty()) std::fill(x, x + len, 0.0);
    for (std::size_t i = 0; i < filters_.size(); ++i) {
      double* out = i == 0 ? x : scratch;
      filters_[i].Run(u_[i] + t0, t0, out, len);
      if (i == 0) {
        for (Eigen::Index j = 0; j < len; ++j) x[j] = 0.0 + x[j];
      } else {
        for (Eigen::Index j = 0; j < len; ++j) x[j] += out[j];
      }
    }
  }

 private:
  std::vector<const double*> u_;
  std::vector<FilterStream> filters_;
};

}  // namespace

// The stages of EstimateIv4 with every derived signal (the simulations, the equation error, the
// prefiltered data) produced piece by piece for a StreamedLaggedGram and never held whole; the
// data are read in place. Every sum is the one of whole-signal filters and LaggedGram.
PolynomialModel Iv4Start(const IoData& data, const PolynomialOrders& orders,
                         const StopFlag* stop) {
  const Eigen::Index n = data.samples();
  const Eigen::Index t0 = orders.MaxLag();
  const int nu = orders.nu();
  const double* y = data.outputs().col(0).data();
  const Eigen::MatrixXd& u = data.inputs();
  const auto u_ptr = InputPointers(u);
  const Eigen::VectorXd arx = StartLeastSquares(ArxColumns(orders, y, u_ptr), y, t0, n, stop);
  const PolynomialModel m1 = ArxModel(orders, arx, data.ts());
  if (orders.na == 0) return m1;  // FIR: least squares is already consistent
  const Eigen::Index p = orders.NumParameters();

  // Signal numbers: y, u_i, then the produced ones.
  const int kY = 0;
  const int kU = 1;
  const int kX = 1 + nu;  // a simulation
  const int kScratch = 2 + nu;
  const int kW = 3 + nu;   // the equation error, then L y
  const int kXf = 4 + nu;  // L x
  const int kUf = 5 + nu;  // L u_i
  const int signals = 5 + 2 * nu;
  const auto windows_for = [&](const StreamedLaggedGram& gram, Eigen::Index history) {
    PieceWindows win(signals, std::max(gram.history(), history), gram.longest_piece());
    win.SetWhole(kY, y);
    for (int i = 0; i < nu; ++i) win.SetWhole(kU + i, u_ptr[static_cast<std::size_t>(i)]);
    return win;
  };

  // Stage 2: IV with instruments from the simulation of the ARX model.
  Eigen::VectorXd theta2;
  {
    StreamedLaggedGram gram(Concatenated(ArxStreamColumns(orders, kY, kU),
                                         ArxStreamColumns(orders, kX, kU)),
                            signals, kY, t0, n, stop);
    PieceWindows win = windows_for(gram, 0);
    win.Allocate(kX);
    if (nu > 1) win.Allocate(kScratch);
    StableSimulation sim(m1, u_ptr);
    for (int c = 0; c < gram.pieces(); ++c) {
      const Eigen::Index b = gram.piece_begin(c);
      const Eigen::Index len = gram.piece_begin(c + 1) - b;
      win.Begin(b);
      sim.Run(b, len, win.at(kX), win.at(kScratch));
      gram.Add(c, win.read());
      if (c + 1 < gram.pieces()) win.Shift(len);
    }
    Eigen::MatrixXd g;
    Eigen::VectorXd r;
    gram.Finish(g, r);
    theta2 = SolveInstrumental(g, r, p);
  }
  const PolynomialModel m2 = ArxModel(orders, theta2, data.ts());

  // Stage 3: an AR model L of the equation error w = A y - sum B_i u_i.
  int nl = orders.na;
  for (int v : orders.nb) nl += v;
  nl = static_cast<int>(std::min<Eigen::Index>(nl, (n - t0) / 4));
  Eigen::VectorXd l = Eigen::VectorXd::Ones(nl + 1);
  {
    const double one = 1.0;
    FilterStream fa(m2.a().data(), static_cast<int>(m2.a().size()), &one, 1, 0);
    std::vector<FilterStream> fb;
    for (int i = 0; i < nu; ++i) {
      fb.emplace_back(m2.b(i).data(), static_cast<int>(m2.b(i).size()), &one, 1, m2.nk(i));
    }
    std::vector<StreamColumn> cols;
    for (int k = 1; k <= nl; ++k) cols.push_back({kW, k, -1.0});
    StreamedLaggedGram gram(cols, signals, kW, t0 + nl, n, stop);
    PieceWindows win = windows_for(gram, 0);
    win.Allocate(kW);
    win.Allocate(kScratch);
    for (int c = 0; c < gram.pieces(); ++c) {
      const Eigen::Index b = gram.piece_begin(c);
      const Eigen::Index len = gram.piece_begin(c + 1) - b;
      win.Begin(b);
      double* w = win.at(kW);
      double* scratch = win.at(kScratch);
      fa.Run(y + b, b, w, len);
      for (int i = 0; i < nu; ++i) {
        fb[static_cast<std::size_t>(i)].Run(u_ptr[static_cast<std::size_t>(i)] + b, b, scratch,
                                            len);
        for (Eigen::Index j = 0; j < len; ++j) w[j] -= scratch[j];
      }
      gram.Add(c, win.read());
      if (c + 1 < gram.pieces()) win.Shift(len);
    }
    Eigen::MatrixXd g;
    Eigen::VectorXd r;
    gram.Finish(g, r);
    const Eigen::LLT<Eigen::MatrixXd> llt(g);
    Eigen::VectorXd theta;
    if (llt.info() == Eigen::Success && llt.rcond() > 1e-10) theta = llt.solve(r);
    if (theta.size() == nl && theta.allFinite()) {
      l.tail(nl) = theta;
    } else {
      // StartLeastSquares' QR on the whole equation error.
      const Eigen::VectorXd w = EquationError(m2, Eigen::Map<const Eigen::VectorXd>(y, n), u);
      std::vector<LaggedColumn> ar_cols;
      for (int k = 1; k <= nl; ++k) ar_cols.push_back({w.data(), k, -1.0});
      l.tail(nl) = StartLeastSquares(ar_cols, w.data(), t0 + nl, n, stop);
    }
  }

  // Stage 4: IV with instruments from the IV model's simulation, everything prefiltered by L.
  const double one = 1.0;
  const int ll = static_cast<int>(l.size());
  FilterStream fy(l.data(), ll, &one, 1, 0);
  FilterStream fx(l.data(), ll, &one, 1, 0);
  std::vector<FilterStream> fu;
  for (int i = 0; i < nu; ++i) fu.emplace_back(l.data(), ll, &one, 1, 0);
  StreamedLaggedGram gram(Concatenated(ArxStreamColumns(orders, kW, kUf),
                                       ArxStreamColumns(orders, kXf, kUf)),
                          signals, kW, t0 + nl, n, stop);
  PieceWindows win = windows_for(gram, nl);  // L x reads nl samples of x before the piece
  win.Allocate(kX);
  if (nu > 1) win.Allocate(kScratch);
  win.Allocate(kW);
  win.Allocate(kXf);
  for (int i = 0; i < nu; ++i) win.Allocate(kUf + i);
  StableSimulation sim(m2, u_ptr);
  for (int c = 0; c < gram.pieces(); ++c) {
    const Eigen::Index b = gram.piece_begin(c);
    const Eigen::Index len = gram.piece_begin(c + 1) - b;
    win.Begin(b);
    sim.Run(b, len, win.at(kX), win.at(kScratch));
    fy.Run(y + b, b, win.at(kW), len);
    fx.Run(win.at(kX), std::min(b, win.history()), win.at(kXf), len);
    for (int i = 0; i < nu; ++i) {
      fu[static_cast<std::size_t>(i)].Run(u_ptr[static_cast<std::size_t>(i)] + b, b,
                                          win.at(kUf + i), len);
    }
    gram.Add(c, win.read());
    if (c + 1 < gram.pieces()) win.Shift(len);
  }
  Eigen::MatrixXd g;
  Eigen::VectorXd r;
  gram.Finish(g, r);
  return ArxModel(orders, SolveInstrumental(g, r, p), data.ts());
}

PolynomialEstimate EstimateArx(const IoData& data, const PolynomialOrders& orders,
                               const StopFlag* stop) {
  const auto start = std::chrono::steady_clock::now();
  RequireArxOrders(data, orders, "ARX");
  const Eigen::Index n = data.samples();
  const Eigen::Index t0 = orders.MaxLag();
  const Eigen::VectorXd& y = data.outputs().col(0);
  const auto cols = ArxColumns(orders, data.outputs().col(0).data(), InputPointers(data.inputs()));
  QrLeastSquares::Solution sol = LaggedLeastSquares(cols, y.data(), t0, n, stop);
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

PolynomialEstimate EstimateIv4(const IoData& data, const PolynomialOrders& orders,
                               const StopFlag* stop) {
  const auto start = std::chrono::steady_clock::now();
  RequireArxOrders(data, orders, "IV4");
  PolynomialEstimate arx = EstimateArx(data, orders, stop);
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
                                         ArxColumns(orders, x1.data(), u_ptr), y.data(), t0, n,
                                         stop);
  const PolynomialModel m2 = ArxModel(orders, iv2.theta, data.ts());

  // Stage 3: an AR model L of the equation error, of order na + sum(nb).
  const Eigen::VectorXd w = EquationError(m2, y, u);
  int nl = orders.na;
  for (int v : orders.nb) nl += v;
  nl = static_cast<int>(std::min<Eigen::Index>(nl, (n - t0) / 4));
  std::vector<LaggedColumn> ar_cols;
  for (int k = 1; k <= nl; ++k) ar_cols.push_back({w.data(), k, -1.0});
  const auto ar = LaggedLeastSquares(ar_cols, w.data(), t0 + nl, n, stop);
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
                                         t0 + nl, n, stop);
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
