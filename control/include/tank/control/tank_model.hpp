// The single-tank rig of the paper, section IV-B: f and g of eqs. 32-33.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

namespace tank::control {

struct TankModelParams {
  double tank_area_m2{0.0154};    // S
  double outlet_area_m2{2.0e-5};  // S_o1, the main discharge
  // [c0, c1, c2] of A(xd) = c0 + c1 xd + c2 xd^2 (eq. 21, identified on the rig).
  std::array<double, 3> inlet_gain_coeffs{0.68, -0.6614, 0.7857};
  double gravity_m_s2{9.81};  // g0 of Torricelli's law, eq. 29
};

class TankModel {
 public:
  TankModel() = default;
  explicit TankModel(const TankModelParams& p) noexcept
      : p_(p), inv_area_(1.0 / p.tank_area_m2), two_g_(2.0 * p.gravity_m_s2) {}

  const TankModelParams& params() const noexcept { return p_; }

  // A(xd), eq. 21: the share of the flow that reaches the tank through the
  // second (bottom) inlet.
  double inlet_gain(double xd_m) const noexcept {
    const auto& c = p_.inlet_gain_coeffs;
    return c[0] + xd_m * (c[1] + xd_m * c[2]);
  }

  // Outflow through an orifice of `area_m2` at level `level_m` (Torricelli,
  // eqs. 25 and 29). A level below 0 has no head, so no outflow.
  double orifice_flow_m3_s(double area_m2, double level_m) const noexcept {
    return area_m2 * std::sqrt(two_g_ * std::max(level_m, 0.0));
  }

  // f(xd) = -S_o1 sqrt(2 g0 xd) / S, eq. 32.
  double f(double xd_m) const noexcept { return -orifice_flow_m3_s(p_.outlet_area_m2, xd_m) * inv_area_; }

  // g(xd) = (1 + A(xd)) / S, eqs. 22 and 33.
  double g(double xd_m) const noexcept { return (1.0 + inlet_gain(xd_m)) * inv_area_; }

 private:
  TankModelParams p_{};
  double inv_area_{1.0 / 0.0154};
  double two_g_{2.0 * 9.81};
};

}  // namespace tank::control
