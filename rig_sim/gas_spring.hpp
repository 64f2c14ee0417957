// The damper's gas spring F_gas(x) = p_g0 A_r (V_g0 / (V_g0 - A_r x))^n (docs/rig_model.md)
// without a libm pow per call (about 125 instructions): tabulated at nodes x_j and expanded about
// the nearest one (about 30). SI units.
//
// With u = A_r x / V_g0, g(u) = (1 - u)^-n and a node u_j: g(u) = g(u_j) (1 - d)^-n,
// d = (u - u_j) / (1 - u_j) = (x - x_j) A_r / (V_g0 - A_r x_j), and (1 - d)^-n = sum_k c_k d^k,
// c_0 = 1, c_k = c_{k-1} (n + k - 1) / k. The nodes are spaced so that |d| < 1/500 everywhere in
// the table; the series is cut after d^6, whose remainder is below c_7 d^7 < 5 * 500^-7 = 6.4e-19
// for n <= 1.67 (Msp25Config::Validate's range), so the force is pow's to a few ulp where pow is exact to that (the
// bundled dampers) and as exact as pow where V_g0 - A_r x loses digits (rig_sim_gas_spring_test
// measures both forms against a long-double evaluation). Beyond the table (an x far past an end
// stop) the force is pow's.
#pragma once

#include <vector>

namespace rigloop::rig_sim {

class GasSpring {
 public:
  // Precharge p_g0 (Pa), rod area A_r (m²), gas volume V_g0 (m³), polytropic index n; the table
  // covers |x| <= reach (m).
  // @pre 1 <= n <= 1.67, 0 < A_r reach < 0.95 V_g0 (Msp25Config::Validate keeps A_r S/2 below
  // 0.9 V_g0; Msp25Dynamics's reach is 1.05 S/2).
  GasSpring(double pressure_pa, double rod_area, double volume_m3, double index, double reach);

  double Force(double x) const {
    const double s = x * per_node_ + offset_;
    // Outside the table (and NaN): the definition.
    if (!(s >= 0.0 && s < node_count_)) return PowForce(x);
    const Node& node = nodes_[static_cast<unsigned>(s)];
    const double d = (x - node.x) * node.scale;
    double series = c_[kTerms - 1];
    for (int k = kTerms - 2; k >= 0; --k) series = series * d + c_[k];
    return node.force * series;
  }
  // The same law by std::pow (the definition the table is checked against).
  double PowForce(double x) const;

 private:
  static constexpr int kTerms = 7;  // c_0..c_6
  struct Node {
    double x, scale, force;  // x_j, A_r / (V_g0 - A_r x_j), p_g0 A_r g(u_j)
  };
  double pressure_pa_, rod_area_, volume_m3_, index_;
  double per_node_, offset_;  // the nearest node's index is floor(x per_node_ + offset_)
  double node_count_;
  double c_[kTerms] = {};
  std::vector<Node> nodes_;
};

}  // namespace rigloop::rig_sim
