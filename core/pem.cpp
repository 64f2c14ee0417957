// Prediction-error minimisation for polynomial models by Levenberg-Marquardt on the exact
// filtered-signal Jacobian (see polynomial_estimation.hpp for the equations), with starts from
// IV4 / Steiglitz-McBride and Hannan-Rissanen.
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "core/block_least_squares.hpp"
#include "core/iv4_start.hpp"
#include "core/levenberg_marquardt.hpp"
#include "core/polynomial_estimation.hpp"
#include "core/polynomial_filter.hpp"

namespace rigloop::core {
namespace {

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Eigen::VectorXd One() { return Eigen::VectorXd::Ones(1); }

Eigen::VectorXd MonicFrom(const Eigen::VectorXd& tail) {
  Eigen::VectorXd p = Eigen::VectorXd::Ones(tail.size() + 1);
  p.tail(tail.size()) = tail;
  return p;
}

Eigen::VectorXd PredictorDenominator(const PolynomialModel& m) {
  Eigen::VectorXd den = m.c();
  for (int i = 0; i < m.nu(); ++i) den = PolyMultiply(den, m.f(i));
  return den;
}

// sum_i x_i^2 over a vector of `size` entries that arrives in pieces, summed in the order of
// Eigen's squaredNorm on that vector (the SSE2 build's reduction: four partial sums over
// i mod 4, a last pair and a last odd entry), so the PEM's loss is the one the stored
// residual vector gave before the pass was streamed, bit for bit.
class SquaredNormInEigenOrder {
 public:
  explicit SquaredNormInEigenOrder(Eigen::Index size) : size_(size), bulk_((size / 4) * 4) {}
  // x[0, len) are entries i0 .. i0 + len - 1.
  void Add(const double* x, Eigen::Index i0, Eigen::Index len) {
    Eigen::Index j = 0;
    for (; j < len && i0 + j < bulk_ && (i0 + j) % 4 != 0; ++j) lane_[(i0 + j) % 4] += x[j] * x[j];
    for (; j + 4 <= len && i0 + j + 4 <= bulk_; j += 4) {
      lane_[0] += x[j] * x[j];
      lane_[1] += x[j + 1] * x[j + 1];
      lane_[2] += x[j + 2] * x[j + 2];
      lane_[3] += x[j + 3] * x[j + 3];
    }
    for (; j < len && i0 + j < bulk_; ++j) lane_[(i0 + j) % 4] += x[j] * x[j];
    for (; j < len; ++j) rest_[i0 + j - bulk_] = x[j] * x[j];
  }
  double Sum() const {
    double r0 = lane_[0] + lane_[2];
    double r1 = lane_[1] + lane_[3];
    if (size_ - bulk_ >= 2) {
      r0 += rest_[0];
      r1 += rest_[1];
    }
    double sum = r0 + r1;
    if (size_ % 2 == 1) sum += rest_[size_ - bulk_ - 1];
    return sum;
  }

 private:
  Eigen::Index size_, bulk_;
  double lane_[4] = {0.0, 0.0, 0.0, 0.0};
  double rest_[3] = {0.0, 0.0, 0.0};
};

// The data of one PEM problem and the pass over them that gives eps and, on request, J^T J and
// J^T eps, in the pieces of a StreamedLaggedGram: every signal (w_i = (B_i/F_i) u_i,
// v = A y - sum w_i, eps = (D/C) v, the transient and the Jacobian's filtered signals) lives
// in a window of one piece plus the history the lags need, so the pass touches O(piece)
// memory whatever N, and every number is the one of whole-signal filters and LaggedGram.
class Problem {
 public:
  Problem(const IoData& data, Eigen::Index skip, const PolynomialModel& structure, int n_ic,
          const StopFlag* stop)
      : n_(data.samples()), t_skip_(std::min(skip, data.samples())), n_ic_(n_ic) {
    y_ = data.outputs().col(0).data();
    for (Eigen::Index i = 0; i < data.nu(); ++i) u_.push_back(data.inputs().col(i).data());
    const int nu = structure.nu();
    // Signal numbers: the residual's, then the Jacobian's.
    int next = 0;
    const auto number = [&next]() { return next++; };
    kV_ = number();
    kE_ = number();
    for (int i = 0; i < nu; ++i) kW_.push_back(number());
    if (n_ic_ > 0) {
      kImpulse_ = number();
      kTau_ = number();
    }
    kA_ = number();
    kC_ = number();
    kD_ = number();
    kIc_ = number();
    kTmp_ = number();
    for (int i = 0; i < nu; ++i) {
      kB_.push_back(number());
      kF_.push_back(number());
    }
    signals_ = next;
    // Columns in PolynomialModel::Parameters() order, then the initial state.
    std::vector<StreamColumn> cols;
    for (int k = 1; k <= structure.na(); ++k) cols.push_back({kA_, k, 1.0});
    for (int i = 0; i < nu; ++i) {
      for (int k = 0; k < structure.nb(i); ++k) cols.push_back({kB_[i], structure.nk(i) + k, -1.0});
    }
    for (int k = 1; k <= structure.nc(); ++k) cols.push_back({kC_, k, -1.0});
    for (int k = 1; k <= structure.nd(); ++k) cols.push_back({kD_, k, 1.0});
    for (int i = 0; i < nu; ++i) {
      for (int k = 1; k <= structure.nf(i); ++k) cols.push_back({kF_[i], k, 1.0});
    }
    for (int j = 0; j < n_ic_; ++j) cols.push_back({kIc_, j, 1.0});
    gram_ = std::make_unique<StreamedLaggedGram>(cols, signals_, kE_, t_skip_, n_, stop);
    // The filters reading a window need nd (D on v and w_i) and n_ic - 1 (the transient's
    // numerator on the impulse) samples before the piece; the lagged products 2 x max lag.
    history_ = std::max<Eigen::Index>({gram_->history(), structure.nd(), n_ic_, 1});
    const Eigen::Index window = history_ + gram_->longest_piece();
    used_.assign(static_cast<std::size_t>(signals_), false);
    const auto use = [&](int s) { used_[static_cast<std::size_t>(s)] = true; };
    use(kV_);
    use(kE_);
    for (int i = 0; i < nu; ++i) use(kW_[i]);
    if (n_ic_ > 0) {
      use(kImpulse_);
      use(kTau_);
      use(kIc_);
    }
    if (structure.na() > 0) use(kA_);
    if (structure.nc() > 0) use(kC_);
    if (structure.nd() > 0) use(kD_);
    bool any_f = false;
    for (int i = 0; i < nu; ++i) {
      if (structure.nb(i) > 0) use(kB_[i]);
      if (structure.nf(i) > 0) use(kF_[i]);
      any_f = any_f || structure.nf(i) > 0;
    }
    if (n_ic_ > 0 && any_f) use(kTmp_);
    windows_.resize(static_cast<std::size_t>(signals_));
    at_.assign(static_cast<std::size_t>(signals_), nullptr);
    for (int sgn = 0; sgn < signals_; ++sgn) {
      if (!used_[static_cast<std::size_t>(sgn)]) continue;
      windows_[static_cast<std::size_t>(sgn)].assign(static_cast<std::size_t>(window), 0.0);
      at_[static_cast<std::size_t>(sgn)] =
          windows_[static_cast<std::size_t>(sgn)].data() + history_;
    }
    at_read_.assign(at_.begin(), at_.end());
  }

  Eigen::Index n() const { return n_; }

  // sum_{t >= t_skip} eps(t)^2 of model m with the initial-state coefficients ic, and with
  // jtj / jte the Gauss-Newton model (J^T J, J^T eps; columns in Parameters() order, then ic).
  double Pass(const PolynomialModel& m, const Eigen::VectorXd& ic, Eigen::MatrixXd* jtj,
              Eigen::VectorXd* jte) {
    const bool jacobian = jtj != nullptr;
    const int nu = m.nu();
    const Eigen::VectorXd one = One();
    const auto filter = [](const Eigen::VectorXd& num, const Eigen::VectorXd& den, int delay) {
      return FilterStream(num.data(), static_cast<int>(num.size()), den.data(),
                          static_cast<int>(den.size()), delay);
    };
    FilterStream fa = filter(m.a(), one, 0);
    std::vector<FilterStream> fw;
    for (int i = 0; i < nu; ++i) fw.push_back(filter(m.b(i), m.f(i), m.nk(i)));
    FilterStream fe = filter(m.d(), m.c(), 0);
    const Eigen::VectorXd den_ic = n_ic_ > 0 ? PredictorDenominator(m) : one;
    FilterStream ftau = filter(n_ic_ > 0 ? ic : one, den_ic, 0);
    // The Jacobian's filters. The B_i and F_i signals share D/(C F_i), the C and D signals
    // 1/C: each pair runs through it side by side (Run2), and the sign of -D/(C F_i) u_i and
    // -(1/C) eps is carried by the column's scale (exact: every product and sum only changes
    // sign).
    FilterStream fsa = filter(m.d(), m.c(), 0);
    std::vector<FilterStream> fbf, ftmp;
    for (int i = 0; i < nu; ++i) {
      fbf.push_back(filter(m.d(), PolyMultiply(m.c(), m.f(i)), 0));
      ftmp.push_back(filter(one, m.f(i), 0));
    }
    FilterStream fcd = filter(one, m.c(), 0);
    FilterStream fic = filter(-one, den_ic, 0);

    SquaredNormInEigenOrder cost(n_ - t_skip_);
    const auto w = [&](int sgn) { return at_[static_cast<std::size_t>(sgn)]; };
    for (int c = 0; c < gram_->pieces(); ++c) {
      const Eigen::Index t0 = gram_->piece_begin(c);
      const Eigen::Index len = gram_->piece_begin(c + 1) - t0;
      const Eigen::Index avail = std::min(t0, history_);
      double* v = w(kV_);
      double* e = w(kE_);
      fa.Run(y_ + t0, t0, v, len);
      for (int i = 0; i < nu; ++i) {
        double* wi = w(kW_[i]);
        fw[i].Run(u_[i] + t0, t0, wi, len);
        for (Eigen::Index j = 0; j < len; ++j) v[j] -= wi[j];
      }
      fe.Run(v, avail, e, len);
      if (n_ic_ > 0) {
        double* impulse = w(kImpulse_);
        double* tau = w(kTau_);
        std::fill(impulse, impulse + len, 0.0);
        if (t0 == 0) impulse[0] = 1.0;
        ftau.Run(impulse, avail, tau, len);
        for (Eigen::Index j = 0; j < len; ++j) e[j] -= tau[j];
      }
      const Eigen::Index from = std::max<Eigen::Index>(t_skip_ - t0, 0);
      if (from < len) cost.Add(e + from, t0 + from - t_skip_, len - from);
      if (jacobian) {
        if (m.na() > 0) fsa.Run(y_ + t0, t0, w(kA_), len);
        for (int i = 0; i < nu; ++i) {
          if (m.nb(i) > 0 && m.nf(i) > 0) {
            fbf[i].Run2(u_[i] + t0, t0, w(kB_[i]), w(kW_[i]), avail, w(kF_[i]), len);
          } else if (m.nb(i) > 0) {
            fbf[i].Run(u_[i] + t0, t0, w(kB_[i]), len);
          } else if (m.nf(i) > 0) {
            fbf[i].Run(w(kW_[i]), avail, w(kF_[i]), len);
          }
        }
        if (m.nc() > 0 && m.nd() > 0) {
          fcd.Run2(e, avail, w(kC_), v, avail, w(kD_), len);
        } else if (m.nc() > 0) {
          fcd.Run(e, avail, w(kC_), len);
        } else if (m.nd() > 0) {
          fcd.Run(v, avail, w(kD_), len);
        }
        if (n_ic_ > 0) {
          // The transient X/(C prod F) moves with F_i too: d tau / d f_ik = -(1/F_i)
          // tau(t-k). (The C columns already use the corrected eps.)
          for (int i = 0; i < nu; ++i) {
            if (m.nf(i) == 0) continue;
            double* tmp = w(kTmp_);
            double* fi = w(kF_[i]);
            ftmp[i].Run(w(kTau_), avail, tmp, len);
            for (Eigen::Index j = 0; j < len; ++j) fi[j] += tmp[j];
          }
          // d eps / d x_j = -q^-j / (C prod F) impulse.
          fic.Run(w(kImpulse_), avail, w(kIc_), len);
        }
        gram_->Add(c, at_read_);
      }
      if (c + 1 < gram_->pieces()) {
        // The last history_ samples become the next piece's history.
        for (int sgn = 0; sgn < signals_; ++sgn) {
          if (!used_[static_cast<std::size_t>(sgn)]) continue;
          double* p = w(sgn);
          std::copy(p + len - history_, p + len, p - history_);
        }
      }
    }
    if (jacobian) gram_->Finish(*jtj, *jte);
    return cost.Sum();
  }

 private:
  Eigen::Index n_ = 0;
  Eigen::Index t_skip_ = 0;  // samples [0, t_skip) are left out of V
  int n_ic_ = 0;
  const double* y_ = nullptr;
  std::vector<const double*> u_;
  int kV_ = 0, kE_ = 0, kImpulse_ = -1, kTau_ = -1, kA_ = 0, kC_ = 0, kD_ = 0, kIc_ = 0, kTmp_ = 0;
  std::vector<int> kW_, kB_, kF_;
  int signals_ = 0;
  std::unique_ptr<StreamedLaggedGram> gram_;
  Eigen::Index history_ = 0;
  std::vector<bool> used_;
  std::vector<std::vector<double>> windows_;
  std::vector<double*> at_;  // sample piece_begin of each window
  std::vector<const double*> at_read_;
};

// C, D and every F_i with roots reflected to modulus <= 1 - margin.
PolynomialModel Stabilized(const PolynomialModel& m, double margin, bool* changed) {
  *changed = false;
  auto fix = [&](const Eigen::VectorXd& poly) {
    if (poly.size() <= 1 || MaxRootModulus(poly) <= 1.0 - margin) return poly;
    *changed = true;
    Eigen::VectorXd r = ReflectIntoUnitCircle(poly, margin);
    r(0) = 1.0;
    return r;
  };
  std::vector<Eigen::VectorXd> f;
  std::vector<Eigen::VectorXd> b;
  std::vector<int> nk;
  for (int i = 0; i < m.nu(); ++i) {
    f.push_back(fix(m.f(i)));
    b.push_back(m.b(i));
    nk.push_back(m.nk(i));
  }
  Eigen::VectorXd c = fix(m.c());
  Eigen::VectorXd d = fix(m.d());
  if (!*changed) return m;
  return PolynomialModel(m.a(), b, c, d, f, nk, m.ts());
}

// Hannan-Rissanen: D v = C e. A long AR model gives e-hat, then v is regressed on its own past
// and the past of e-hat. Returns {D, C}, both stabilised.
std::pair<Eigen::VectorXd, Eigen::VectorXd> FitArma(const Eigen::VectorXd& v, int nd, int nc,
                                                    Eigen::Index t_begin) {
  const Eigen::Index n = v.size();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(1);
  Eigen::VectorXd c = Eigen::VectorXd::Ones(1);
  if (nc == 0 && nd == 0) return {d, c};
  Eigen::VectorXd ehat;
  int m = 0;
  if (nc > 0) {
    m = static_cast<int>(std::min<Eigen::Index>(std::max(3 * (nc + nd), 10), (n - t_begin) / 10));
    m = std::max(m, nc + nd);
    std::vector<LaggedColumn> cols;
    for (int k = 1; k <= m; ++k) cols.push_back({v.data(), k, -1.0});
    const Eigen::VectorXd ar = StartLeastSquares(cols, v.data(), t_begin + m, n);
    ehat = Filter(MonicFrom(ar), One(), v);
    ehat.head(std::min<Eigen::Index>(t_begin + m, n)).setZero();
  }
  std::vector<LaggedColumn> cols;
  for (int k = 1; k <= nd; ++k) cols.push_back({v.data(), k, -1.0});
  for (int k = 1; k <= nc; ++k) cols.push_back({ehat.data(), k, 1.0});
  const Eigen::Index start = t_begin + m + std::max(nc, nd);
  const Eigen::VectorXd theta = StartLeastSquares(cols, v.data(), std::min(start, n), n);
  d = MonicFrom(theta.head(nd));
  c = MonicFrom(theta.tail(nc));
  d = ReflectIntoUnitCircle(d, 1e-3);
  c = ReflectIntoUnitCircle(c, 1e-3);
  d(0) = 1.0;
  c(0) = 1.0;
  return {d, c};
}

IoData SingleInput(const IoData& data, int i) {
  return IoData(data.inputs().col(i), data.outputs().col(0), data.ts(), {data.input_names()[i]},
                {data.output_names()[0]});
}

// Adds the noise model to a deterministic start (A, B_i, F_i): C, D from the ARMA fit of
// v = A y - sum (B_i/F_i) u_i.
PolynomialModel WithNoiseModel(const IoData& data, const PolynomialOrders& orders,
                               const Eigen::VectorXd& a, const std::vector<Eigen::VectorXd>& b,
                               const std::vector<Eigen::VectorXd>& f) {
  PolynomialModel det(a, b, One(), One(), f, orders.nk, data.ts());
  Eigen::VectorXd c = One();
  Eigen::VectorXd d = One();
  if (orders.nc > 0 || orders.nd > 0) {
    const Eigen::VectorXd v = det.Residuals(data.outputs().col(0), data.inputs());
    std::tie(d, c) = FitArma(v, orders.nd, orders.nc, orders.MaxLag());
  }
  return PolynomialModel(a, b, c, d, f, orders.nk, data.ts());
}

// Start 1: IV4 for the deterministic part, Hannan-Rissanen for the noise part.
// Start 2: Steiglitz-McBride for F (structures without A), plain ARX for A.
PolynomialModel InitialModel(const IoData& data, const PolynomialOrders& orders, int which,
                             const StopFlag* stop) {
  const int nu = orders.nu();
  Eigen::VectorXd a = Eigen::VectorXd::Ones(orders.na + 1);
  std::vector<Eigen::VectorXd> b(nu);
  std::vector<Eigen::VectorXd> f(nu);
  const bool any_f = std::any_of(orders.nf.begin(), orders.nf.end(), [](int v) { return v > 0; });
  if (orders.na > 0 || !any_f) {
    // A (or FIR) structure for the input path; F starts at 1.
    PolynomialOrders arx = orders;
    arx.nc = arx.nd = 0;
    std::fill(arx.nf.begin(), arx.nf.end(), 0);
    const PolynomialModel est =
        (which == 0 && orders.na > 0) ? Iv4Start(data, arx, stop)
                                      : EstimateArx(data, arx, stop).model;
    a = est.a();
    for (int i = 0; i < nu; ++i) {
      b[i] = est.b(i);
      f[i] = Eigen::VectorXd::Zero(orders.nf[i] + 1);
      f[i](0) = 1.0;
    }
  } else {
    // No A: each input path B_i/F_i from a single-input fit (other inputs act as noise).
    for (int i = 0; i < nu; ++i) {
      const IoData di = nu == 1 ? data : SingleInput(data, i);
      const PolynomialOrders arx = PolynomialOrders::Arx(orders.nf[i], orders.nb[i], orders.nk[i]);
      if (orders.nb[i] == 0) {
        b[i].resize(0);
        f[i] = One();
        continue;
      }
      const PolynomialModel est = Iv4Start(di, arx, stop);
      Eigen::VectorXd fi = ReflectIntoUnitCircle(est.a(), 1e-3);
      Eigen::VectorXd bi = est.b();
      if (which == 1 && orders.nf[i] > 0) {
        // Steiglitz-McBride: refit B/F on data prefiltered by 1/F, a few rounds.
        const Eigen::VectorXd ui = di.inputs().col(0);
        const Eigen::VectorXd yi = di.outputs().col(0);
        for (int round = 0; round < 8; ++round) {
          const IoData filtered = IoData::Siso(Filter(One(), fi, ui), Filter(One(), fi, yi));
          const PolynomialEstimate sm = EstimateArx(filtered, arx, stop);
          fi = ReflectIntoUnitCircle(sm.model.a(), 1e-3);
          bi = sm.model.b();
        }
      }
      fi(0) = 1.0;
      f[i] = fi;
      b[i] = bi;
    }
  }
  return WithNoiseModel(data, orders, a, b, f);
}

struct LmOutcome {
  PolynomialModel model;
  LevenbergMarquardtSummary lm;
  // J^T J at the solution, over the model parameters and then the n_ic initial-state ones.
  Eigen::MatrixXd jtj;
  int n_ic = 0;
};

// V(theta) as the minimiser sees it: F = sum eps^2 over t >= t_skip (s = 1), theta the model
// parameters followed by the n_ic initial-state coefficients. Plus reflects the roots of C, D
// and F_i into the unit disc.
class PemProblem final : public LevenbergMarquardtProblem {
 public:
  PemProblem(const IoData& data, const PolynomialModel& start, const PemOptions& options,
             Eigen::Index skip)
      : n_ic_(options.initial_condition == InitialCondition::kEstimate
                  ? std::max(1, start.PredictorTransientOrder())
                  : 0),
        p_(data, skip, start, n_ic_, options.stop),
        model_(start),
        trial_(start),
        ic_(Eigen::VectorXd::Zero(n_ic_)),
        trial_ic_(ic_),
        margin_(options.stability_margin) {}

  Eigen::VectorXd Start() const {
    Eigen::VectorXd theta(model_.NumParameters() + n_ic_);
    theta << model_.Parameters(), ic_;
    return theta;
  }
  int n_ic() const { return n_ic_; }
  const PolynomialModel& model() const { return model_; }  // at the current point
  const Eigen::MatrixXd& jtj() const { return jtj_; }      // of the last Linearize

  // While steps are being accepted, the pass at a trial point also forms the Gauss-Newton
  // model there (the signals are at hand only during the pass), ready for the Linearize
  // that follows acceptance; after a rejection the trials are residuals only until one is
  // accepted, and Linearize then runs its own pass.
  bool Evaluate(const Eigen::VectorXd& theta, double* cost) override {
    if (evaluated_) rejected_ = true;  // the last trial was not accepted
    trial_ = model_.WithParameters(theta.head(model_.NumParameters()));
    trial_ic_ = theta.tail(n_ic_);
    trial_has_gn_ = !rejected_;
    *cost = trial_has_gn_ ? p_.Pass(trial_, trial_ic_, &trial_jtj_, &trial_jte_)
                          : p_.Pass(trial_, trial_ic_, nullptr, nullptr);
    evaluated_ = true;
    return true;
  }
  void Accept(const Eigen::VectorXd&) override {
    model_ = trial_;
    ic_ = trial_ic_;
    has_gn_ = trial_has_gn_;
    if (has_gn_) {
      jtj_.swap(trial_jtj_);
      jte_.swap(trial_jte_);
    }
    evaluated_ = false;
    rejected_ = false;
  }
  void Linearize(const Eigen::VectorXd&, GaussNewtonModel* gn) override {
    if (!has_gn_) p_.Pass(model_, ic_, &jtj_, &jte_);
    has_gn_ = true;
    gn->jtj = jtj_;
    gn->jtr = jte_;
    gn->scale = 1.0;
  }
  Eigen::VectorXd Plus(const Eigen::VectorXd& theta, const Eigen::VectorXd& delta) override {
    const Eigen::Index n_model = model_.NumParameters();
    const Eigen::VectorXd candidate = theta + delta;
    bool changed = false;
    const PolynomialModel stable =
        Stabilized(model_.WithParameters(candidate.head(n_model)), margin_, &changed);
    Eigen::VectorXd out(candidate.size());
    out << stable.Parameters(), candidate.tail(n_ic_);
    return out;
  }

 private:
  int n_ic_;
  Problem p_;
  PolynomialModel model_;  // at the current point
  PolynomialModel trial_;  // at the last evaluated point
  Eigen::VectorXd ic_, trial_ic_;
  Eigen::MatrixXd jtj_, trial_jtj_;  // at the current point / at the trial
  Eigen::VectorXd jte_, trial_jte_;
  bool has_gn_ = false;        // jtj_, jte_ are at the current point
  bool trial_has_gn_ = false;  // trial_jtj_, trial_jte_ are at the trial point
  bool evaluated_ = false;     // a trial was evaluated since the last Accept
  bool rejected_ = false;      // a trial was rejected since the last Accept
  double margin_;
};

// Levenberg-Marquardt with the gain-ratio damping from mu = 1e-4 and three stop tests: the
// Gauss-Newton decrement (PemOptions::function_tolerance), the step (step_tolerance) and the
// damping limit 1e16 (no progress); every damped solve counts as an iteration.
LevenbergMarquardtOptions LmOptions(const PemOptions& options, bool check_rank) {
  LevenbergMarquardtOptions lm;
  lm.max_iterations = options.max_iterations;
  lm.iteration_unit = IterationUnit::kTrialStep;
  lm.damping_rule = DampingRule::kGainRatio;
  lm.initial_damping = 1e-4;
  lm.max_damping = 1e16;
  lm.gradient_tolerance = options.function_tolerance;
  lm.function_tolerance = 0.0;
  lm.step_tolerance = options.step_tolerance;
  lm.step_max_decrease = 1e-8;
  lm.check_rank_at_solution = check_rank;
  // Gauss-Newton converges linearly (rate 0.35 per step on the BJ(2,2,2,2,1) benchmark of
  // docs/performance.md) when the residuals at the optimum are coloured, as for any structure
  // below the true one; the secant second-order term halves the steps there.
  lm.secant_second_order = true;
  lm.stop = options.stop;
  return lm;
}

// check_rank: the covariance will be taken from this run (its J'J at the solution, rank tested).
LmOutcome LevenbergMarquardt(const IoData& data, const PolynomialModel& start,
                             const PemOptions& options, Eigen::Index skip, bool check_rank = true) {
  bool changed = false;
  PemProblem problem(data, Stabilized(start, options.stability_margin, &changed), options, skip);
  Eigen::VectorXd theta = problem.Start();
  const LevenbergMarquardtSummary summary =
      MinimizeLevenbergMarquardt(LmOptions(options, check_rank), problem, &theta);
  if (summary.termination_type == LevenbergMarquardtTermination::kInvalidStart) {
    throw std::invalid_argument("PEM start gives a non-finite loss (data scaling?)");
  }
  return LmOutcome{problem.model(), summary, problem.jtj(), problem.n_ic()};
}

void FinishEstimate(PolynomialEstimate& est, const LmOutcome& lm, Eigen::Index used_samples) {
  const Eigen::Index d = est.model.NumParameters();
  const Eigen::Index all = d + lm.n_ic;
  const double lambda =
      lm.lm.final_cost / static_cast<double>(std::max<Eigen::Index>(used_samples - all, 1));
  est.model.set_noise_variance(lambda);
  est.summary.method = "PEM (Levenberg-Marquardt)";
  est.summary.status = ToEstimationStatus(lm.lm.termination_type);
  est.summary.message = lm.lm.message;
  est.summary.iterations = lm.lm.iterations;
  est.summary.initial_loss = lm.lm.initial_cost / static_cast<double>(used_samples);
  est.summary.loss = lm.lm.final_cost / static_cast<double>(used_samples);
  // The model block of the joint covariance (the initial state is a nuisance parameter).
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(lm.jtj);
  est.model.set_parameter_covariance(lambda * cod.pseudoInverse().topLeftCorner(d, d));
}

void RequirePemInput(const IoData& data, const PolynomialOrders& orders,
                     const PemOptions& options) {
  options.Validate();
  if (data.ny() != 1) {
    throw std::invalid_argument("polynomial models need one output channel, data has " +
                                std::to_string(data.ny()));
  }
  orders.Validate(static_cast<int>(data.nu()), data.samples());
  data.RequireExcitation();
}

Eigen::Index SkipFor(const PemOptions& options, int max_lag) {
  return options.initial_condition == InitialCondition::kSkip ? max_lag : 0;
}

int MaxLagOf(const PolynomialModel& m) {
  int lag = std::max({m.na(), m.nc(), m.nd()});
  for (int i = 0; i < m.nu(); ++i) lag = std::max({lag, m.nk(i) + m.nb(i) - 1, m.nf(i)});
  return lag;
}

}  // namespace

std::string ToString(InitialCondition ic) {
  switch (ic) {
    case InitialCondition::kZero:
      return "zero";
    case InitialCondition::kSkip:
      return "skip";
    case InitialCondition::kEstimate:
      return "estimate";
  }
  return "zero";
}

InitialCondition InitialConditionFromString(std::string_view text) {
  if (text == "zero") return InitialCondition::kZero;
  if (text == "skip") return InitialCondition::kSkip;
  if (text == "estimate") return InitialCondition::kEstimate;
  throw std::invalid_argument("unknown initial condition '" + std::string(text) +
                              "' (expected zero, skip or estimate)");
}

bool PemOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(function_tolerance >= 0.0)) return fail("function_tolerance must be >= 0");
  if (!(step_tolerance >= 0.0)) return fail("step_tolerance must be >= 0");
  if (max_start_samples < 100) return fail("max_start_samples must be >= 100");
  if (!(stability_margin > 0.0 && stability_margin < 0.5)) {
    return fail("stability_margin must lie in (0, 0.5)");
  }
  return true;
}

void PemOptions::Validate() const {
  std::string error;
  if (!IsValid(&error)) throw std::invalid_argument("PEM options: " + error);
}

double PredictionErrorLoss(const PolynomialModel& model, const IoData& data,
                           InitialCondition initial_condition) {
  if (initial_condition == InitialCondition::kEstimate) {
    const Eigen::VectorXd y = data.outputs().col(0);
    const Eigen::VectorXd e = y - model.Predict(y, data.inputs(), 1, InitialState::kEstimate);
    return e.squaredNorm() / static_cast<double>(e.size());
  }
  const Eigen::VectorXd e = model.Residuals(data.outputs().col(0), data.inputs());
  const Eigen::Index skip = initial_condition == InitialCondition::kSkip
                                ? std::min<Eigen::Index>(MaxLagOf(model), e.size() - 1)
                                : 0;
  return e.tail(e.size() - skip).squaredNorm() / static_cast<double>(e.size() - skip);
}

PolynomialEstimate RefinePem(const IoData& data, const PolynomialModel& start,
                             const PemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  options.Validate();
  if (data.ny() != 1 || data.nu() != start.nu()) {
    throw std::invalid_argument("data does not match the model's inputs/outputs");
  }
  const Eigen::Index skip = SkipFor(options, MaxLagOf(start));
  const LmOutcome lm = LevenbergMarquardt(data, start, options, skip);
  PolynomialEstimate est{lm.model, {}};
  FinishEstimate(est, lm, data.samples() - skip);
  est.summary.wall_s = Seconds(t_start);
  return est;
}

PolynomialEstimate EstimatePem(const IoData& data, const PolynomialOrders& orders,
                               const PemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  RequirePemInput(data, orders, options);
  const bool is_arx = orders.nc == 0 && orders.nd == 0 &&
                      std::all_of(orders.nf.begin(), orders.nf.end(), [](int v) { return v == 0; });
  if (is_arx) return EstimateArx(data, orders, options.stop);

  const Eigen::Index n = data.samples();
  const bool coarse = n > 2 * options.max_start_samples;
  std::optional<IoData> head;  // the first max_start_samples samples when coarse; no copy else
  if (coarse) head.emplace(data.Range(0, options.max_start_samples));
  const IoData& start_data = coarse ? *head : data;
  const Eigen::Index skip = SkipFor(options, orders.MaxLag());

  auto run_start = [&](int which) {
    PolynomialModel start = InitialModel(start_data, orders, which, options.stop);
    if (coarse) start = LevenbergMarquardt(start_data, start, options, skip, false).model;
    return LevenbergMarquardt(data, start, options, skip);
  };
  LmOutcome best = run_start(0);
  int starts = 1;
  const bool poor = !best.lm.converged;
  if (options.second_start && (poor || options.always_second_start)) {
    LmOutcome second = run_start(1);
    ++starts;
    if (second.lm.final_cost < best.lm.final_cost) best = std::move(second);
  }
  PolynomialEstimate est{best.model, {}};
  FinishEstimate(est, best, n - skip);
  est.summary.starts = starts;
  est.summary.wall_s = Seconds(t_start);
  return est;
}

}  // namespace rigloop::core
