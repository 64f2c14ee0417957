#include "core/state_space_pem.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "core/levenberg_marquardt.hpp"
#include "core/state_space_kernels.hpp"

namespace rigloop::core {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using kernels::AddProduct;

// Samples per block of the sensitivity pass: the forcing of 60 directions of order 8 for a
// block (n d x kBlock doubles, 240 KB) stays in the second-level cache.
constexpr Index kBlock = 64;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Which blocks are free, and where they sit in the parameter vector.
struct Layout {
  Index n = 0, m = 0, l = 0;
  bool d = false, k = false, x0 = false;
  Index Size() const {
    return n * n + n * m + l * n + (d ? l * m : 0) + (k ? n * l : 0) + (x0 ? n : 0);
  }
};

struct Blocks {
  MatrixXd a, b, c, d, k;
  VectorXd x0;
};

VectorXd Pack(const Layout& lay, const Blocks& m) {
  VectorXd v(lay.Size());
  Index o = 0;
  const auto put = [&](const MatrixXd& x) {
    v.segment(o, x.size()) = Eigen::Map<const VectorXd>(x.data(), x.size());
    o += x.size();
  };
  put(m.a);
  put(m.b);
  put(m.c);
  if (lay.d) put(m.d);
  if (lay.k) put(m.k);
  if (lay.x0) put(m.x0);
  return v;
}

// Unpacks v; blocks that are not free are zero (a direction) or copied from `fixed`.
Blocks Unpack(const Layout& lay, const VectorXd& v, const Blocks* fixed) {
  Blocks m;
  Index o = 0;
  const auto get = [&](Index r, Index c) {
    MatrixXd x = Eigen::Map<const MatrixXd>(v.data() + o, r, c);
    o += r * c;
    return x;
  };
  m.a = get(lay.n, lay.n);
  m.b = get(lay.n, lay.m);
  m.c = get(lay.l, lay.n);
  m.d = lay.d ? get(lay.l, lay.m) : (fixed ? fixed->d : MatrixXd::Zero(lay.l, lay.m));
  m.k = lay.k ? get(lay.n, lay.l) : (fixed ? fixed->k : MatrixXd::Zero(lay.n, lay.l));
  m.x0 = lay.x0 ? VectorXd(get(lay.n, 1)) : (fixed ? fixed->x0 : VectorXd::Zero(lay.n));
  return m;
}

// Orthonormal basis of the complement of the similarity directions dA = E A - A E,
// dB = E B, dC = -C E, dK = E K, dx0 = E x0 at the point m.
MatrixXd LocalBasis(const Layout& lay, const Blocks& m) {
  const Index n = lay.n;
  const Index p = lay.Size();
  MatrixXd q(p, n * n);
  for (Index j = 0; j < n; ++j) {
    for (Index i = 0; i < n; ++i) {
      Blocks dm;
      MatrixXd e = MatrixXd::Zero(n, n);
      e(i, j) = 1.0;
      dm.a = e * m.a - m.a * e;
      dm.b = e * m.b;
      dm.c = -m.c * e;
      dm.d = MatrixXd::Zero(lay.l, lay.m);
      dm.k = e * m.k;
      dm.x0 = e * m.x0;
      q.col(j * n + i) = Pack(lay, dm);
    }
  }
  Eigen::JacobiSVD<MatrixXd> svd(q, Eigen::ComputeFullU);
  const VectorXd& sv = svd.singularValues();
  Index rank = 0;
  const double tol = 1e-10 * std::max(sv(0), 1.0);
  while (rank < sv.size() && sv(rank) > tol) ++rank;
  return svd.matrixU().rightCols(p - rank);
}

// Runs the predictor; returns false when it is unstable or the result is not finite.
bool Residuals(const Blocks& m, const MatrixXd& ut, const MatrixXd& yt, MatrixXd* et,
               MatrixXd* xh) {
  const MatrixXd a_bar = m.a - m.k * m.c;
  if (SpectralRadius(a_bar) >= 1.0) return false;
  const Index n = m.a.rows(), nu = ut.rows(), l = yt.rows();
  const Index n_samples = ut.cols();
  // xh(t+1) = [Abar Bbar K] z(t), e(t) = y(t) - [C D] z(t), z(t) = [xh(t); u(t); y(t)].
  MatrixXd g(n, n + nu + l), h(l, n + nu);
  g << a_bar, m.b - m.k * m.d, m.k;
  h << m.c, m.d;
  et->resize(l, n_samples);
  if (xh != nullptr) xh->resize(n, n_samples);
  VectorXd z(n + nu + l), x_next(n), yh(l);
  z.head(n) = m.x0;
  for (Index t = 0; t < n_samples; ++t) {
    if (xh != nullptr) std::copy_n(z.data(), n, xh->data() + t * n);
    const double* y = yt.data() + t * l;
    std::copy_n(ut.data() + t * nu, nu, z.data() + n);
    std::copy_n(y, l, z.data() + n + nu);
    kernels::Product(h.data(), l, n + nu, z.data(), yh.data());
    double* e = et->data() + t * l;
    for (Index r = 0; r < l; ++r) e[r] = y[r] - yh(r);
    kernels::Product(g.data(), n, n + nu + l, z.data(), x_next.data());
    std::copy_n(x_next.data(), n, z.data());
  }
  return et->allFinite();
}

// log det of the residual covariance (the criterion) and that covariance.
double Criterion(const MatrixXd& et, MatrixXd* lambda) {
  *lambda = (et * et.transpose()) / static_cast<double>(et.cols());
  const Eigen::LLT<MatrixXd> llt(*lambda);
  if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
  return 2.0 * MatrixXd(llt.matrixL()).diagonal().array().log().sum();
}

// The criterion F = log det((1/N) sum e e') over the free blocks packed by Pack. Steps are
// taken in the local coordinates of LocalBasis (x [+] delta = x + basis delta); the
// Gauss-Newton model is that of the whitened sum of squares sum e' Lambda^-1 e at the current
// Lambda, s = 1/N: d log det Lambda = (2/N) sum e' Lambda^-1 de.
class StateSpaceProblem final : public LevenbergMarquardtProblem {
 public:
  StateSpaceProblem(const Layout& lay, const MatrixXd& ut, const MatrixXd& yt, Blocks fixed,
                    bool modal)
      : lay_(lay), ut_(ut), yt_(yt), fixed_(std::move(fixed)), modal_(modal) {}

  // The model at the current point and its residual covariance.
  const Blocks& current() const { return cur_; }
  const MatrixXd& lambda() const { return lambda_; }
  Index free_parameters() const { return basis_.cols(); }
  int modal_linearizations() const { return modal_linearizations_; }

  bool Evaluate(const VectorXd& x, double* cost) override {
    if (have_trial_ && x == trial_x_) {  // the start, already run by the caller
      *cost = trial_v_;
      return true;
    }
    have_trial_ = false;
    trial_ = Unpack(lay_, x, &fixed_);
    if (!Residuals(trial_, ut_, yt_, &et_trial_, &xh_trial_)) return false;
    trial_v_ = Criterion(et_trial_, &lambda_trial_);
    trial_x_ = x;
    have_trial_ = true;
    *cost = trial_v_;
    return true;
  }
  void Accept(const VectorXd&) override {
    cur_ = trial_;
    et_.swap(et_trial_);
    xh_.swap(xh_trial_);
    lambda_ = lambda_trial_;
    have_trial_ = false;
  }
  void Linearize(const VectorXd&, GaussNewtonModel* model) override;
  VectorXd Plus(const VectorXd& x, const VectorXd& delta) override { return x + basis_ * delta; }

 private:
  const Layout lay_;
  const MatrixXd& ut_;
  const MatrixXd& yt_;
  const Blocks fixed_;  // the blocks that are not free
  const bool modal_;    // the modal sensitivity pass where it applies
  int modal_linearizations_ = 0;
  Blocks cur_, trial_;
  MatrixXd et_, xh_, lambda_;
  MatrixXd et_trial_, xh_trial_, lambda_trial_;
  VectorXd trial_x_;
  double trial_v_ = 0.0;
  bool have_trial_ = false;
  MatrixXd basis_;  // local coordinates at cur_
};

// What both sensitivity passes need at the current point, whitened by Lc^-1 (Lambda = Lc Lc').
struct SensitivityInputs {
  MatrixXd a_bar;    // Abar = A - K C
  MatrixXd gbig;     // n d x nz: G_i = [dAbar dBbar dK] of direction i in rows i n .. i n + n - 1
  MatrixXd hbig;     // l d x (n + m): Lc^-1 [dC dD] of direction i in rows i l .. i l + l - 1
  MatrixXd dx0;      // n x d
  MatrixXd c_white;  // Lc^-1 C
  MatrixXd lc_inv;   // Lc^-1
};

// The direct pass: the sensitivities S(t) = d xh(t) / d zeta (n x d) of every direction,
// S(t+1) = Abar S(t) + G_i z(t), S(0) = dx0, and J'J as a rank update of their outputs.
void DirectPass(const SensitivityInputs& in, const MatrixXd& xh, const MatrixXd& ut,
                const MatrixXd& yt, const MatrixXd& et, GaussNewtonModel* model) {
  const Index n = in.a_bar.rows(), m = ut.rows(), l = yt.rows();
  const Index nz = n + m + l;
  const Index n_samples = ut.cols();
  const Index d = in.dx0.cols();
  MatrixXd& jtj = model->jtj;
  VectorXd& jte = model->jtr;
  jtj = MatrixXd::Zero(d, d);
  jte = VectorXd::Zero(d);
  // S(t+1) is formed in place in the forcing block's column t, so the recursion copies nothing.
  MatrixXd zc(nz, kBlock);
  MatrixXd forcing(n * d, kBlock), output(l * d, kBlock);
  MatrixXd jc(kBlock * l, d);
  MatrixXd sx = in.dx0;  // S(t) at the start of the block
  for (Index t0 = 0; t0 < n_samples; t0 += kBlock) {
    const Index rows = std::min(kBlock, n_samples - t0);
    zc.topLeftCorner(n, rows) = xh.middleCols(t0, rows);
    zc.block(n, 0, m, rows) = ut.middleCols(t0, rows);
    zc.block(n + m, 0, l, rows) = yt.middleCols(t0, rows);
    forcing.leftCols(rows).noalias() = in.gbig * zc.leftCols(rows);
    output.leftCols(rows).noalias() = in.hbig * zc.topLeftCorner(n + m, rows);
    const double* s_now = sx.data();
    for (Index r = 0; r < rows; ++r) {
      // d e_w / d zeta = -(Lc^-1 C S + Lc^-1 H z), l x d, into rows r l .. r l + l - 1.
      double* de = output.col(r).data();
      AddProduct(in.c_white.data(), l, n, s_now, d, de);
      jc.middleRows(r * l, l) = -Eigen::Map<const MatrixXd>(de, l, d);
      double* s_next = forcing.col(r).data();
      AddProduct(in.a_bar.data(), n, n, s_now, d, s_next);
      s_now = s_next;
    }
    sx = Eigen::Map<const MatrixXd>(s_now, n, d);
    const auto jb = jc.topRows(rows * l);
    const MatrixXd ew = in.lc_inv * et.middleCols(t0, rows);
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(jb.transpose());
    jte.noalias() += jb.transpose() * Eigen::Map<const VectorXd>(ew.data(), rows * l);
  }
  jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
}

// Above this 1-norm condition number of Abar's eigenvector matrix the modal pass is not used:
// its J'J carries rounding of about eps cond(V)^2 relative to |J|^2 (the direct pass's eps).
constexpr double kMaxModalCondition = 1e4;
// The free responses lambda^t below this are set to 0: no denormal arithmetic on long records,
// and their products with phi are far below the rounding of the sums they would join.
constexpr double kNegligibleFreeResponse = 1e-150;

// The modal pass. With Abar = V diag(lambda) V^-1, S(t) of direction i is
//   S(t) = sum_k sum_j V(:, j) (V^-1 G_i)(j, k) f_jk(t) + sum_j V(:, j) (V^-1 dx0_i)(j) lambda_j^t,
//   f_jk(t + 1) = lambda_j f_jk(t) + z_k(t), f_jk(0) = 0:
// every direction's d e_w / d zeta is a fixed combination of the same p = n nz (+ n) + n + m
// signals phi(t) = [f(t); lambda^t; xh(t); u(t)] (one first-order filter per mode and signal of
// z = [xh; u; y] instead of n d sensitivities), so J'J = sum_r M_r' (sum_t phi phi') M_r and
// J'e_w = -sum_r M_r' sum_t phi e_w,r, M_r (p x d) the combination for whitened output r. A
// complex pair (lambda, conj lambda) adds up to twice the real part of lambda's term: its two
// real signals are the real and imaginary parts of f of lambda. sum phi phi' is not summed
// sample by sample: its filtered block solves a Stein equation in sum f z' and sum z z' (below),
// so a sample costs about n (nz + 1) (nz + l) + (nz + l)^2 / 2 multiply-adds and the filters'
// 2 n (nz + 1) (1,800 for n = 8, 2x2) instead of the direct pass's n d (2 n + m + 2 l) +
// l d (n + m) + d^2 l / 2 (14,100 for d = 56).
// False (nothing written) when Abar's eigenvectors are too ill-conditioned for it.
bool ModalPass(const SensitivityInputs& in, const MatrixXd& xh, const MatrixXd& ut,
               const MatrixXd& yt, const MatrixXd& et, bool x0_free, GaussNewtonModel* model) {
  using Complex = std::complex<double>;
  const Index n = in.a_bar.rows(), m = ut.rows(), l = yt.rows();
  const Index nz = n + m + l;
  const Index n_samples = ut.cols();
  const Index d = in.dx0.cols();
  const Eigen::EigenSolver<MatrixXd> eigen(in.a_bar);
  if (eigen.info() != Eigen::Success) return false;
  const Eigen::VectorXcd& lambda = eigen.eigenvalues();
  const Eigen::MatrixXcd v = eigen.eigenvectors();
  const Eigen::FullPivLU<Eigen::MatrixXcd> lu(v);
  if (!lu.isInvertible()) return false;
  const Eigen::MatrixXcd v_inv = lu.inverse();
  const double condition = v.cwiseAbs().colwise().sum().maxCoeff() *
                           v_inv.cwiseAbs().colwise().sum().maxCoeff();
  if (!(condition <= kMaxModalCondition)) return false;
  // Each real eigenvalue takes one slot of a signal's n filter states, each complex pair two.
  struct Mode {
    Index index, slot;
    bool pair;
    double re, im;
  };
  std::vector<Mode> modes;
  for (Index j = 0, slot = 0; j < n; ++j) {
    const Complex z = lambda(j);
    if (z.imag() == 0.0) {
      modes.push_back({j, slot, false, z.real(), 0.0});
      slot += 1;
      continue;
    }
    // EigenSolver returns a pair as lambda, conj(lambda) with conjugate eigenvectors.
    if (j + 1 >= n || lambda(j + 1) != std::conj(z)) return false;
    modes.push_back({j, slot, true, z.real(), z.imag()});
    slot += 2;
    ++j;
  }
  // phi = [f; xh; u]: f holds one group of n filter states per signal of z and, when x0 is
  // free, a last group for lambda^t (the same recursion without input, from f(0) = 1 in the
  // first slot of each mode instead of 0).
  const Index groups = nz + (x0_free ? 1 : 0);
  const Index p_filtered = n * groups, p_raw = n + m;
  const Index p = p_filtered + p_raw;
  // M = [M_0 .. M_l-1], column r d + i: the combination giving (d e_w / d zeta_i)_r = -phi' M.
  MatrixXd coef = MatrixXd::Zero(p, l * d);
  const Eigen::MatrixXcd cv = in.c_white.cast<Complex>() * v;
  for (Index i = 0; i < d; ++i) {
    const Eigen::MatrixXcd w = v_inv * in.gbig.middleRows(i * n, n).cast<Complex>();
    const Eigen::VectorXcd w0 = v_inv * in.dx0.col(i).cast<Complex>();
    for (Index r = 0; r < l; ++r) {
      double* col = coef.col(r * d + i).data();
      const auto put = [&](const Mode& mode, Index row, Complex a) {
        if (mode.pair) {
          col[row] = 2.0 * a.real();
          col[row + 1] = -2.0 * a.imag();
        } else {
          col[row] = a.real();
        }
      };
      for (const Mode& mode : modes) {
        const Complex c = cv(r, mode.index);
        for (Index k = 0; k < nz; ++k) put(mode, k * n + mode.slot, c * w(mode.index, k));
        if (x0_free) put(mode, nz * n + mode.slot, c * w0(mode.index));
      }
      for (Index j = 0; j < p_raw; ++j) col[p_filtered + j] = in.hbig(i * l + r, j);
    }
  }
  // Accumulated per block, with w = [z; e_w]: sum f w' and sum w w' (X = sum f z' and
  // Z = sum z z', from which sum phi phi' follows below, and sum phi e_w'), one product each.
  const Index nw = nz + l;
  MatrixXd fw = MatrixXd::Zero(p_filtered, nw);
  MatrixXd ww = MatrixXd::Zero(nw, nw);
  MatrixXd fc(p_filtered, kBlock), wc(nw, kBlock);  // f(t) and w(t) of a block's samples
  VectorXd f = VectorXd::Zero(p_filtered);
  for (const Mode& mode : modes) {
    if (x0_free) f(nz * n + mode.slot) = 1.0;
  }
  const VectorXd f_start = f;
  for (Index t0 = 0; t0 < n_samples; t0 += kBlock) {
    const Index rows = std::min(kBlock, n_samples - t0);
    wc.topLeftCorner(n, rows) = xh.middleCols(t0, rows);
    wc.block(n, 0, m, rows) = ut.middleCols(t0, rows);
    wc.block(n + m, 0, l, rows) = yt.middleCols(t0, rows);
    wc.block(nz, 0, l, rows).noalias() = in.lc_inv * et.middleCols(t0, rows);
    for (Index c = 0; c < rows; ++c) {
      std::copy_n(f.data(), p_filtered, fc.col(c).data());
      const double* z = wc.col(c).data();
      double* fk = f.data();
      for (Index k = 0; k < nz; ++k, fk += n) {
        const double s = z[k];
        for (const Mode& mode : modes) {
          double* x = fk + mode.slot;
          if (mode.pair) {
            const double re = x[0], im = x[1];
            x[0] = mode.re * re - mode.im * im + s;
            x[1] = mode.im * re + mode.re * im;
          } else {
            x[0] = mode.re * x[0] + s;
          }
        }
      }
      if (x0_free) {
        for (const Mode& mode : modes) {
          double* x = fk + mode.slot;
          if (mode.pair) {
            const double re = x[0], im = x[1];
            x[0] = mode.re * re - mode.im * im;
            x[1] = mode.im * re + mode.re * im;
            if (std::abs(x[1]) < kNegligibleFreeResponse) x[1] = 0.0;
          } else {
            x[0] *= mode.re;
          }
          if (std::abs(x[0]) < kNegligibleFreeResponse) x[0] = 0.0;
        }
      }
    }
    const auto wb = wc.leftCols(rows);
    fw.noalias() += fc.leftCols(rows) * wb.transpose();
    ww.selfadjointView<Eigen::Lower>().rankUpdate(wb);
  }
  ww.triangularView<Eigen::StrictlyUpper>() = ww.transpose();
  const auto sum_fz = fw.leftCols(nz);
  // The filtered block P = sum_{t<N} f f' of f(t+1) = L f(t) + E z(t) (L = I_groups (x) the
  // modes' 1 x 1 and 2 x 2 blocks, E puts z_k into the first slot of each of signal k's modes):
  // summing f(t+1) f(t+1)' over t gives the Stein equation
  //   P - L P L' = L X E' + E X' L' + E Z E' + f(0) f(0)' - f(N) f(N)',
  // solved block by block, (I - L_b (x) L_a) vec P_ab = vec Q_ab (its eigenvalues 1 - lambda_a
  // lambda_b, |lambda| < 1). The sums over the record are X and Z: per sample p_f (nz + l) +
  // (nz + l)^2 / 2 multiply-adds instead of p^2 / 2.
  MatrixXd lx(p_filtered, nz);  // L X, so that L X E' is (L X) E'
  for (Index k = 0; k < groups; ++k) {
    for (const Mode& mode : modes) {
      const Index r0 = k * n + mode.slot;
      if (mode.pair) {
        lx.row(r0) = mode.re * sum_fz.row(r0) - mode.im * sum_fz.row(r0 + 1);
        lx.row(r0 + 1) = mode.im * sum_fz.row(r0) + mode.re * sum_fz.row(r0 + 1);
      } else {
        lx.row(r0) = mode.re * sum_fz.row(r0);
      }
    }
  }
  MatrixXd q = f_start * f_start.transpose() - f * f.transpose();
  for (Index k = 0; k < nz; ++k) {
    for (const Mode& mode : modes) {
      const Index c0 = k * n + mode.slot;  // E's column k has its ones in rows c0
      q.col(c0) += lx.col(k);
      q.row(c0) += lx.col(k).transpose();
      for (Index k2 = 0; k2 < nz; ++k2) {
        for (const Mode& mode2 : modes) q(c0, k2 * n + mode2.slot) += ww(k, k2);
      }
    }
  }
  MatrixXd gram(p, p);  // sum phi phi'
  {
    using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 4, 4>;
    using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 4, 1>;
    std::vector<Small> blocks;  // L_a per mode
    for (const Mode& mode : modes) {
      Small b(mode.pair ? 2 : 1, mode.pair ? 2 : 1);
      if (mode.pair) {
        b << mode.re, -mode.im, mode.im, mode.re;
      } else {
        b(0, 0) = mode.re;
      }
      blocks.push_back(b);
    }
    const Index nm = static_cast<Index>(modes.size());
    for (Index ka = 0; ka < groups; ++ka) {
      for (Index ma = 0; ma < nm; ++ma) {
        const Small& la = blocks[ma];
        const Index ra = ka * n + modes[ma].slot, sa = la.rows();
        for (Index kb = 0; kb <= ka; ++kb) {
          for (Index mb = 0; mb < nm; ++mb) {
            const Small& lb = blocks[mb];
            const Index rb = kb * n + modes[mb].slot, sb = lb.rows();
            // vec(L_a P L_b') = (L_b (x) L_a) vec P
            Small system(sa * sb, sa * sb);
            for (Index j = 0; j < sb; ++j) {
              for (Index jj = 0; jj < sb; ++jj) {
                system.block(j * sa, jj * sa, sa, sa) = -lb(j, jj) * la;
              }
            }
            system.diagonal().array() += 1.0;
            SmallVec rhs(sa * sb);
            for (Index j = 0; j < sb; ++j) rhs.segment(j * sa, sa) = q.block(ra, rb + j, sa, 1);
            const SmallVec sol = system.partialPivLu().solve(rhs);
            for (Index j = 0; j < sb; ++j) {
              gram.block(ra, rb + j, sa, 1) = sol.segment(j * sa, sa);
              gram.block(rb + j, ra, 1, sa) = sol.segment(j * sa, sa).transpose();
            }
          }
        }
      }
    }
  }
  gram.block(p_filtered, 0, p_raw, p_filtered) = sum_fz.leftCols(p_raw).transpose();
  gram.block(0, p_filtered, p_filtered, p_raw) = sum_fz.leftCols(p_raw);
  gram.block(p_filtered, p_filtered, p_raw, p_raw) = ww.topLeftCorner(p_raw, p_raw);
  MatrixXd cross(p, l);  // sum phi e_w'
  cross.topRows(p_filtered) = fw.rightCols(l);
  cross.bottomRows(p_raw) = ww.block(0, nz, p_raw, l);
  const MatrixXd gram_coef = gram * coef;
  MatrixXd& jtj = model->jtj;
  VectorXd& jte = model->jtr;
  jtj = MatrixXd::Zero(d, d);
  jte = VectorXd::Zero(d);
  for (Index r = 0; r < l; ++r) {
    const auto m_r = coef.middleCols(r * d, d);
    jtj.noalias() += m_r.transpose() * gram_coef.middleCols(r * d, d);
    jte.noalias() -= m_r.transpose() * cross.col(r);
  }
  jtj = 0.5 * (jtj + jtj.transpose()).eval();
  return true;
}

void StateSpaceProblem::Linearize(const VectorXd&, GaussNewtonModel* model) {
  const Index n = lay_.n, m = lay_.m, l = lay_.l;
  const Index nz = n + m + l;
  const Blocks& cur = cur_;
  basis_ = LocalBasis(lay_, cur);
  const MatrixXd& basis = basis_;
  const Index d = basis.cols();
  SensitivityInputs in;
  // Whitening with the current covariance: W = Lambda^-1 = Lc^-T Lc^-1, folded into the output
  // equation once: the whitened error derivative is -(Lc^-1 C Sx + Lc^-1 H_i z).
  const Eigen::LLT<MatrixXd> lam_llt(lambda_);
  in.lc_inv = lam_llt.matrixL().solve(MatrixXd::Identity(l, l));
  in.c_white = in.lc_inv * cur.c;
  // Per direction i: G_i = [dAbar dBbar dK] acting on z = [xh; u; y], Lc^-1 H_i = Lc^-1 [dC dD]
  // on [xh; u], stacked so that one product over a block of samples gives every direction's
  // forcing (a matrix product instead of one matrix-vector product per sample).
  in.gbig.resize(n * d, nz);
  in.hbig.resize(l * d, n + m);
  in.dx0.resize(n, d);
  for (Index i = 0; i < d; ++i) {
    const Blocks dm = Unpack(lay_, basis.col(i), nullptr);
    in.gbig.middleRows(i * n, n) << dm.a - dm.k * cur.c - cur.k * dm.c,
        dm.b - dm.k * cur.d - cur.k * dm.d, dm.k;
    MatrixXd h(l, n + m);
    h << dm.c, dm.d;
    in.hbig.middleRows(i * l, l).noalias() = in.lc_inv * h;
    in.dx0.col(i) = dm.x0;
  }
  in.a_bar = cur.a - cur.k * cur.c;
  if (modal_ && ModalPass(in, xh_, ut_, yt_, et_, lay_.x0, model)) {
    ++modal_linearizations_;
  } else {
    DirectPass(in, xh_, ut_, yt_, et_, model);
  }
  model->scale = 1.0 / static_cast<double>(ut_.cols());
}

// Levenberg-Marquardt as levmar runs it: from mu = 1e-3, a rejected step raises mu tenfold and
// is retried from the same linearisation, at most 12 times (then no step lowers F: at a
// minimum); an accepted one lowers it tenfold, to 1e-9 at least. Converged when two accepted
// steps in a row improve F = log det by less than options.tolerance (relative to max(1, |F|),
// since F crosses zero).
LevenbergMarquardtOptions LmOptions(const StateSpacePemOptions& options) {
  LevenbergMarquardtOptions lm;
  lm.max_iterations = options.max_iterations;
  lm.iteration_unit = IterationUnit::kLinearization;
  lm.damping_rule = DampingRule::kFixedFactor;
  lm.initial_damping = 1e-3;
  lm.damping_factor = 10.0;
  lm.min_damping = 1e-9;
  lm.max_damping = std::numeric_limits<double>::infinity();
  lm.max_consecutive_rejections = 12;
  lm.min_relative_diagonal = 1e-12;
  lm.gradient_tolerance = 0.0;
  lm.function_tolerance = options.tolerance;
  lm.function_tolerance_repeats = 2;
  lm.min_cost_scale = 1.0;
  lm.step_tolerance = 0.0;
  lm.stop = options.stop;
  return lm;
}

}  // namespace

bool StateSpacePemOptions::Validate(std::string* error) const {
  if (max_iterations < 0) {
    if (error) *error = "ssest: max_iterations " + std::to_string(max_iterations) + " < 0";
    return false;
  }
  if (!(tolerance >= 0.0)) {
    if (error) *error = "ssest: tolerance " + std::to_string(tolerance) + " is negative";
    return false;
  }
  return true;
}

StateSpacePemResult RefineStateSpacePem(const StateSpaceModel& initial, const MatrixXd& u,
                                        const MatrixXd& y, const StateSpacePemOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  if (u.cols() != initial.nu() || y.cols() != initial.ny() || u.rows() != y.rows()) {
    throw std::invalid_argument("ssest: data are " + std::to_string(u.rows()) + "x" +
                                std::to_string(u.cols()) + " inputs and " +
                                std::to_string(y.rows()) + "x" + std::to_string(y.cols()) +
                                " outputs, the model has " + std::to_string(initial.nu()) +
                                " inputs and " + std::to_string(initial.ny()) + " outputs");
  }
  if (!u.allFinite() || !y.allFinite())
    throw std::invalid_argument("ssest: data contain NaN or inf");
  Layout lay;
  lay.n = initial.order();
  lay.m = initial.nu();
  lay.l = initial.ny();
  lay.d = options.estimate_d;
  lay.k = options.estimate_k;
  lay.x0 = options.estimate_x0;
  const Index n_samples = u.rows();
  if (n_samples * lay.l <= lay.Size()) {
    throw std::invalid_argument("ssest: " + std::to_string(n_samples) +
                                " samples are too few for " + std::to_string(lay.Size()) +
                                " parameters of order " + std::to_string(lay.n));
  }
  const MatrixXd ut = u.transpose();
  const MatrixXd yt = y.transpose();
  Blocks cur{initial.a(), initial.b(), initial.c(), initial.d(), initial.k(), initial.x0()};

  StateSpacePemResult result;
  result.summary.method = "state-space PEM (Levenberg-Marquardt)";
  std::string note;
  std::unique_ptr<StateSpaceProblem> problem =
      std::make_unique<StateSpaceProblem>(lay, ut, yt, cur, options.modal_sensitivities);
  VectorXd x = Pack(lay, cur);
  double v0 = 0.0;
  if (!problem->Evaluate(x, &v0)) {
    cur.k.setZero();  // fall back to the output-error predictor
    problem = std::make_unique<StateSpaceProblem>(lay, ut, yt, cur, options.modal_sensitivities);
    x = Pack(lay, cur);
    if (!problem->Evaluate(x, &v0)) {
      throw std::invalid_argument("ssest: the initial model is unstable (|eig(A)| >= 1)");
    }
    note = "initial predictor unstable, started from K = 0";
  }
  const LevenbergMarquardtSummary lm = MinimizeLevenbergMarquardt(LmOptions(options), *problem, &x);
  const Blocks& fit = problem->current();
  result.free_parameters = problem->free_parameters();
  result.modal_linearizations = problem->modal_linearizations();
  result.summary.status = ToEstimationStatus(lm.termination_type);
  result.summary.message = note.empty() ? lm.message : note + "; " + lm.message;
  result.summary.iterations = lm.iterations;
  result.summary.initial_loss = std::exp(lm.initial_cost);
  result.summary.loss = std::exp(lm.final_cost);
  result.model =
      StateSpaceModel(fit.a, fit.b, fit.c, fit.d, fit.k, fit.x0, initial.ts(), problem->lambda());
  result.summary.wall_s = Seconds(t_start);
  return result;
}

StateSpacePemResult EstimateStateSpacePem(const MatrixXd& u, const MatrixXd& y,
                                          const SubspaceOptions& subspace,
                                          StateSpacePemOptions options, double ts,
                                          SubspaceResult* start) {
  const auto t_start = std::chrono::steady_clock::now();
  SubspaceResult initial = EstimateSubspace(u, y, subspace, ts);
  options.estimate_d = options.estimate_d || subspace.feedthrough;
  StateSpacePemResult result = RefineStateSpacePem(initial.model, u, y, options);
  result.summary.wall_s = Seconds(t_start);  // the subspace start included
  if (start != nullptr) *start = std::move(initial);
  return result;
}

}  // namespace rigloop::core
