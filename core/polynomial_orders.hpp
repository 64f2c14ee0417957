// The orders of a polynomial model structure in MATLAB's conventions, and the factories for
// the named structures:
//   arx [na nb nk], armax [na nb nc nk], ararx [na nb nd nk], oe [nb nf nk],
//   bj [nb nc nd nf nk], pem [na nb nc nd nf nk].
// For several inputs, nb, nf and nk hold one entry per input.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace rigloop::core {

struct PolynomialOrders {
  int na = 0;
  std::vector<int> nb;
  int nc = 0;
  int nd = 0;
  std::vector<int> nf;
  std::vector<int> nk;

  static PolynomialOrders Arx(int na, int nb, int nk);
  static PolynomialOrders Armax(int na, int nb, int nc, int nk);
  static PolynomialOrders Ararx(int na, int nb, int nd, int nk);
  static PolynomialOrders Oe(int nb, int nf, int nk);
  static PolynomialOrders Bj(int nb, int nc, int nd, int nf, int nk);
  static PolynomialOrders Pem(int na, int nb, int nc, int nd, int nf, int nk);

  int nu() const { return static_cast<int>(nb.size()); }
  // Number of free parameters: na + nc + nd + sum(nb) + sum(nf).
  Eigen::Index NumParameters() const;
  // Longest lag any regressor reaches: max(na, nc, nd, nk_i + nb_i - 1, nf_i).
  int MaxLag() const;
  // "arx:2,2,3" style text (MATLAB order) for messages.
  std::string ToString() const;

  // @throws std::invalid_argument naming the order if any is negative, if nb, nf and nk do not
  //         all have nu entries, if no parameter is free, or if `samples` (when > 0) is too
  //         short: it must exceed MaxLag() + 2 * NumParameters() + 1.
  void Validate(int data_inputs, Eigen::Index samples = 0) const;
};

}  // namespace rigloop::core
