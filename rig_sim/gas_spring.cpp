#include "rig_sim/gas_spring.hpp"

#include <cassert>
#include <cmath>

namespace rigloop::rig_sim {

GasSpring::GasSpring(double pressure_pa, double rod_area, double volume_m3, double index,
                     double reach)
    : pressure_pa_(pressure_pa), rod_area_(rod_area), volume_m3_(volume_m3), index_(index) {
  const double u_reach = rod_area * reach / volume_m3;
  assert(u_reach > 0.0 && u_reach < 0.95);
  // A spacing of (1 - u_reach) / 256 in u keeps |d| <= (spacing / 2) / (1 - u_j) below 1/500 at
  // every node (the last one lies at most one spacing past u_reach).
  const double spacing_m = (1.0 - u_reach) / 256.0 * volume_m3 / rod_area;
  const int count = static_cast<int>(std::ceil(2.0 * reach / spacing_m)) + 1;
  per_node_ = 1.0 / spacing_m;
  offset_ = reach * per_node_ + 0.5;
  node_count_ = count;
  nodes_.resize(static_cast<std::size_t>(count));
  // The node forces by pow, in double: long double would be more exact near V_g0 - A_r x -> 0,
  // but valgrind computes x87 arithmetic in double, and a callgrind run must replay the same.
  for (int j = 0; j < count; ++j) {
    const double x = -reach + j * spacing_m;
    nodes_[static_cast<std::size_t>(j)] = {x, rod_area / (volume_m3 - rod_area * x),
                                           PowForce(x)};
  }
  c_[0] = 1.0;
  for (int k = 1; k < kTerms; ++k) c_[k] = c_[k - 1] * (index + k - 1) / k;
}

double GasSpring::PowForce(double x) const {
  return pressure_pa_ * rod_area_ * std::pow(volume_m3_ / (volume_m3_ - rod_area_ * x), index_);
}

}  // namespace rigloop::rig_sim
