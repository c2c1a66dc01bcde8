#pragma once
// Caltech ducted fan, paper eq. (20):
//
//   m x''     + F_Xa - F_Xb cos(theta) - F_Zb sin(theta)       = 0
//   m z''     + F_Za + F_Xb sin(theta) - F_Zb cos(theta)       = m g_eff
//   J theta'' - M_a  + (1/r_s) I_p Omega x' cos(theta) - F_Zb r_f = 0
//
//   F_Xa = D cos(gamma) + L sin(gamma),  F_Za = -D sin(gamma) + L cos(gamma)
//   gamma = atan2(-z', x')  (flight path angle),  alpha = theta - gamma
//   L = q S C_L(alpha),  D = q S C_D(alpha),  M_a = c_bar S C_M(alpha),  q = rho V^2 / 2
//
// State (x, z, theta, x', z', theta') with z DOWN and theta = pi/2 at hover; input
// u = (F_Xb, F_Zb) [N]. Hover: F_Xb = m g_eff, F_Zb = 0.
//
// The paper writes M_a = c_bar S C_M(alpha) without q; we use the dimensionally consistent
// q c_bar S C_M(alpha) (a moment that vanishes at rest). The wind-tunnel fits of [22] are
// not public: the aerodynamic defaults are ASSUMPTIONS (flat-plate-like curves):
//   C_L = cl_alpha sin(alpha) cos(alpha),  C_D = cd0 + cd_alpha sin^2(alpha),
//   C_M = cm_alpha sin(alpha) cos(alpha).
//
// With a = V sin(alpha) = sin(theta) x' + cos(theta) z' and b = V cos(alpha) =
// cos(theta) x' - sin(theta) z', these curves make L, D, M_a polynomials in the velocity;
// only F_Xa = (D x' - L z') / V and F_Za = (D z' + L x') / V divide by V, which we
// smooth as V_s = sqrt(V^2 + v_eps^2) (v_eps = 1e-3 m/s) so the model is C-infinity
// at rest and exact to O(v_eps^2) elsewhere. Templated for Ceres Jets.
#include <cmath>
#include <string>

#include "harrier/model/types.hpp"

namespace harrier::model {

/// Smoothing speed v_eps of V_s = sqrt(V^2 + v_eps^2) in the aerodynamic loads [m/s].
constexpr double kAeroSmoothingSpeed = 1e-3;

struct DuctedFanParams {
  // Graichen & Petit (2009) hover instance of the Caltech testbed.
  double mass_kg = 2.2;         // m
  double inertia_kg_m2 = 0.05;  // J
  double r_f_m = 0.2;           // thrust vectoring moment arm
  double mg_eff_n = 4.0;        // effective weight on the counterweighted stand
  // Aerodynamics: ASSUMED values (see header comment).
  double rho_kg_m3 = 1.2;     // air density
  double wing_area_m2 = 0.1;  // S
  double chord_m = 0.2;       // c_bar
  double cl_alpha = 2.0;
  double cd0 = 0.1;
  double cd_alpha = 1.0;
  double cm_alpha = -0.05;
  // Gyroscopic coefficient I_p Omega / r_s [kg m/s]: ASSUMED.
  double gyro_coeff = 0.01;

  /// Empty string when valid, else "field = value: rule" for the first bad field.
  std::string Validate() const;
  double GravityEff() const { return mg_eff_n / mass_kg; }
};

/// Aerodynamic loads (F_Xa, F_Za, M_a) of eq. (20) [N, N, N m] from s = sin(theta),
/// c = cos(theta) (callers that need them too compute them once); T may be a Ceres Jet.
template <typename T>
Eigen::Matrix<T, 3, 1> DuctedFanAeroLoadsSinCos(const DuctedFanParams& p, const T& s, const T& c,
                                                const T& x_dot, const T& z_dot) {
  using std::sqrt;
  const T a = s * x_dot + c * z_dot;  // V sin(alpha)
  const T b = c * x_dot - s * z_dot;  // V cos(alpha)
  const T v2 = x_dot * x_dot + z_dot * z_dot;
  const double half_rho_s = 0.5 * p.rho_kg_m3 * p.wing_area_m2;
  const T lift = half_rho_s * p.cl_alpha * a * b;
  const T drag = half_rho_s * (p.cd0 * v2 + p.cd_alpha * a * a);
  const T moment = half_rho_s * p.chord_m * p.cm_alpha * a * b;
  const T v_s = sqrt(v2 + kAeroSmoothingSpeed * kAeroSmoothingSpeed);
  Eigen::Matrix<T, 3, 1> loads;
  loads << (drag * x_dot - lift * z_dot) / v_s, (drag * z_dot + lift * x_dot) / v_s, moment;
  return loads;
}

/// The same at pitch theta.
template <typename T>
Eigen::Matrix<T, 3, 1> DuctedFanAeroLoads(const DuctedFanParams& p, const T& theta, const T& x_dot,
                                          const T& z_dot) {
  using std::cos;
  using std::sin;
  return DuctedFanAeroLoadsSinCos(p, T(sin(theta)), T(cos(theta)), x_dot, z_dot);
}

/// Accelerations (x'', z'', theta'') of eq. (20) for state q and input u; T may be a Jet.
template <typename T>
Eigen::Matrix<T, 3, 1> DuctedFanAccelerations(const DuctedFanParams& p,
                                              const Eigen::Matrix<T, kStateDim, 1>& q,
                                              const Eigen::Matrix<T, kInputDim, 1>& u) {
  using std::cos;
  using std::sin;
  const T s = sin(q(kTheta));
  const T c = cos(q(kTheta));
  const Eigen::Matrix<T, 3, 1> aero = DuctedFanAeroLoadsSinCos(p, s, c, q(kXDot), q(kZDot));
  Eigen::Matrix<T, 3, 1> acc;
  acc(0) = (-aero(0) + u(kU0) * c + u(kU1) * s) / p.mass_kg;
  acc(1) = (p.mg_eff_n - aero(1) - u(kU0) * s + u(kU1) * c) / p.mass_kg;
  acc(2) = (aero(2) - p.gyro_coeff * q(kXDot) * c + u(kU1) * p.r_f_m) / p.inertia_kg_m2;
  return acc;
}

class DuctedFan {
 public:
  /// Throws std::invalid_argument("DuctedFan(): ...") on invalid parameters.
  explicit DuctedFan(const DuctedFanParams& params = {});

  const DuctedFanParams& params() const { return params_; }

  /// dq/dt = f(q, u).
  StateVector Derivative(const StateVector& q, const InputVector& u) const;

  /// Analytic Jacobians of Derivative() at (q, u).
  Linearization Linearize(const StateVector& q, const InputVector& u) const;

  /// Hover equilibrium at position (x, z): theta = pi/2, rates zero.
  static StateVector HoverState(double x_m, double z_m);
  /// Input that holds hover: (m g_eff, 0).
  InputVector HoverInput() const;

  /// Aerodynamic body loads (F_Xa, F_Za, M_a) of eq. (20) at velocity (x', z') and theta.
  Eigen::Vector3d AeroLoads(const StateVector& q) const;

 private:
  DuctedFanParams params_;
};

}  // namespace harrier::model
