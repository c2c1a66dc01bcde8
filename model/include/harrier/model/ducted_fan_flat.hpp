#pragma once
// Partially flat ducted fan (paper eq. 18-20): outputs z = (x, z, theta) with derivatives
// up to 2, flat vector Z = (x, x', x'', z, z', z'', theta, theta', theta'').
//
//   state  q = alpha(Z) = (x, z, theta, x', z', theta')
//   input  u = beta(Z), from the first two equations of eq. (20):
//            a1 = m x'' + F_Xa,  a2 = m z'' + F_Za - m g_eff
//            F_Xb = a1 cos(theta) - a2 sin(theta),  F_Zb = a1 sin(theta) + a2 cos(theta)
//   residual Phi(Z) = J theta'' - M_a + (I_p Omega / r_s) x' cos(theta) - F_Zb r_f   [N m]
//            (the third equation, enforced at every breakpoint as Phi = 0)
//
// The aerodynamic loads come from model::DuctedFanAeroLoadsSinCos, so the planner and the
// simulated plant share one model. z points DOWN, theta = pi/2 at hover.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "harrier/model/ducted_fan.hpp"

namespace harrier::model {

constexpr int kDuctedFanFlatDim = 9;
constexpr int kDuctedFanMaxDerivative = 2;

/// The flat vector's layout: output j's d-th derivative is Z[3 j + d]; Bit() marks an
/// entry in a PointFunction::NonlinearFlatMask.
namespace flat {
constexpr int kX = 0, kXDot = 1, kXDdot = 2;
constexpr int kZ = 3, kZDot = 4, kZDdot = 5;
constexpr int kTheta = 6, kThetaDot = 7, kThetaDdot = 8;
/// The outputs, in the order of NTG's outputs.
constexpr int kOutputX = 0, kOutputZ = 1, kOutputTheta = 2;
constexpr uint64_t Bit(int entry) { return uint64_t{1} << entry; }
}  // namespace flat

// Flat entries Z = (x, x', x'', z, z', z'', theta, theta', theta'') that DuctedFanFromFlat's
// inputs and residual are nonlinear in (PointFunction::NonlinearFlatMask): the aerodynamic
// loads depend on (x', z', theta), the inputs rotate (x'', z'') by theta; the positions,
// theta' and theta'' enter linearly, and the state is Z itself.
constexpr uint64_t kDuctedFanNonlinearFlat = flat::Bit(flat::kXDot) | flat::Bit(flat::kXDdot) |
                                             flat::Bit(flat::kZDot) | flat::Bit(flat::kZDdot) |
                                             flat::Bit(flat::kTheta);

/// state (6), input (2) and the residual of the third equation of eq. (20) from Z.
template <typename T>
void DuctedFanFromFlat(const model::DuctedFanParams& p, const T* z, T* state, T* input,
                       T* residual) {
  using std::cos;
  using std::sin;
  const T& x_d = z[flat::kXDot];
  const T& z_d = z[flat::kZDot];
  const T& theta = z[flat::kTheta];
  const T s = sin(theta);
  const T c = cos(theta);
  const Eigen::Matrix<T, 3, 1> aero = model::DuctedFanAeroLoadsSinCos(p, s, c, x_d, z_d);
  const T a1 = p.mass_kg * z[flat::kXDdot] + aero(0);
  const T a2 = p.mass_kg * z[flat::kZDdot] + aero(1) - p.mg_eff_n;
  const T f_xb = a1 * c - a2 * s;
  const T f_zb = a1 * s + a2 * c;
  if (state != nullptr) {
    state[0] = z[flat::kX];
    state[1] = z[flat::kZ];
    state[2] = theta;
    state[3] = x_d;
    state[4] = z_d;
    state[5] = z[flat::kThetaDot];
  }
  if (input != nullptr) {
    input[0] = f_xb;
    input[1] = f_zb;
  }
  if (residual != nullptr) {
    *residual = p.inertia_kg_m2 * z[flat::kThetaDdot] - aero(2) + p.gyro_coeff * x_d * c - f_zb * p.r_f_m;
  }
}

}  // namespace harrier::model
