#include "core/polynomial_orders.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace rigloop::core {

PolynomialOrders PolynomialOrders::Arx(int na, int nb, int nk) {
  return {na, {nb}, 0, 0, {0}, {nk}};
}
PolynomialOrders PolynomialOrders::Armax(int na, int nb, int nc, int nk) {
  return {na, {nb}, nc, 0, {0}, {nk}};
}
PolynomialOrders PolynomialOrders::Ararx(int na, int nb, int nd, int nk) {
  return {na, {nb}, 0, nd, {0}, {nk}};
}
PolynomialOrders PolynomialOrders::Oe(int nb, int nf, int nk) { return {0, {nb}, 0, 0, {nf}, {nk}}; }
PolynomialOrders PolynomialOrders::Bj(int nb, int nc, int nd, int nf, int nk) {
  return {0, {nb}, nc, nd, {nf}, {nk}};
}
PolynomialOrders PolynomialOrders::Pem(int na, int nb, int nc, int nd, int nf, int nk) {
  return {na, {nb}, nc, nd, {nf}, {nk}};
}

Eigen::Index PolynomialOrders::NumParameters() const {
  Eigen::Index n = Eigen::Index{na} + nc + nd;  // in 64 bits, as MaxLag
  for (int v : nb) n += v;
  for (int v : nf) n += v;
  return n;
}

int PolynomialOrders::MaxLag() const {
  // nk + nb - 1 in 64 bits: two orders near INT_MAX overflowed int (found by model_spec_fuzz,
  // "oe:1111151111,0,1111151116"); saturated, such orders then fail Validate's length check.
  std::int64_t lag = std::max({na, nc, nd});
  for (std::size_t i = 0; i < nb.size(); ++i) {
    lag = std::max<std::int64_t>(lag, std::int64_t{nk.at(i)} + nb[i] - 1);
    lag = std::max<std::int64_t>(lag, nf.at(i));
  }
  return static_cast<int>(std::min<std::int64_t>(lag, std::numeric_limits<int>::max()));
}

std::string PolynomialOrders::ToString() const {
  std::ostringstream out;
  auto list = [&out](const std::vector<int>& v) {
    if (v.size() == 1) {
      out << v[0];
      return;
    }
    out << "[";
    for (std::size_t i = 0; i < v.size(); ++i) out << (i ? " " : "") << v[i];
    out << "]";
  };
  out << "na=" << na << " nb=";
  list(nb);
  out << " nc=" << nc << " nd=" << nd << " nf=";
  list(nf);
  out << " nk=";
  list(nk);
  return out.str();
}

void PolynomialOrders::Validate(int data_inputs, Eigen::Index samples) const {
  auto fail = [this](const std::string& why) {
    throw std::invalid_argument("model orders (" + ToString() + "): " + why);
  };
  if (na < 0 || nc < 0 || nd < 0) fail("orders must be >= 0");
  if (nb.size() != nf.size() || nb.size() != nk.size()) fail("nb, nf and nk need one entry per input");
  if (nu() != data_inputs) {
    fail("structure has " + std::to_string(nu()) + " inputs, data has " +
         std::to_string(data_inputs));
  }
  for (int i = 0; i < nu(); ++i) {
    if (nb[i] < 0 || nf[i] < 0) fail("orders must be >= 0");
    if (nk[i] < 0) fail("delay nk must be >= 0");
    if (nb[i] == 0 && nf[i] > 0) fail("nf > 0 needs nb > 0");
  }
  if (NumParameters() == 0) fail("no free parameter");
  if (samples > 0) {
    const Eigen::Index needed = MaxLag() + 2 * NumParameters() + 2;
    if (samples < needed) {
      fail("too large for the data: " + std::to_string(NumParameters()) +
           " parameters need at least " + std::to_string(needed) + " samples, data has " +
           std::to_string(samples));
    }
  }
}

}  // namespace rigloop::core
