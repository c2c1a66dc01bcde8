#pragma once
// Flat formulation of the PVTOL (paper eq. 3-5; python-control's pvtol model with c = 0).
//
// Flat outputs z1 = x - eps sin(theta), z2 = y + eps cos(theta), eps = J / (m r) (eq. 4).
// Reverse map from z = (z1, z1', .., z1'''', z2, .., z2'''') (eq. 5):
//   theta = atan2(-z1'', z2'' + g),  (a, b) = (-z1'', z2'' + g)
//   theta'  = (b a' - a b') / (a^2 + b^2)
//   theta'' = (b a'' - a b'') / (a^2 + b^2) - (b a' - a b') 2 (a a' + b b') / (a^2 + b^2)^2
//   x = z1 + eps sin(theta),  y = z2 - eps cos(theta)  (and derivatives)
//   f1 = J theta'' / r,  f2 = m (-x'' sin(theta) + (y'' + g) cos(theta))
// Exact for the undamped model (c = 0); singular where z'' = (0, -g) (free fall).
#include <Eigen/Core>
#include <cmath>
#include <memory>

#include "harrier/model/pvtol.hpp"
#include "harrier/ntg/ocp.hpp"

namespace harrier::examples {

constexpr int kPvtolFlatDim = 10;  // two outputs, derivatives 0..4

/// state (x, y, theta, x', y', theta') and input (f1, f2) from the flat vector z.
template <typename T>
void PvtolFromFlat(const model::PvtolParams& p, const T* z, T* state, T* input) {
  using std::atan2;
  using std::cos;
  using std::sin;
  const double eps = p.Epsilon();
  const double g = p.g_m_s2;
  const T* z1 = z;
  const T* z2 = z + 5;
  const T a = -z1[2];
  const T a1 = -z1[3];
  const T a2 = -z1[4];
  const T b = z2[2] + g;
  const T b1 = z2[3];
  const T b2 = z2[4];
  const T den = a * a + b * b;
  const T num1 = b * a1 - a * b1;
  const T theta = atan2(a, b);
  const T theta_d = num1 / den;
  const T theta_dd = (b * a2 - a * b2) / den - num1 * 2.0 * (a * a1 + b * b1) / (den * den);
  const T s = sin(theta);
  const T c = cos(theta);
  state[0] = z1[0] + eps * s;
  state[1] = z2[0] - eps * c;
  state[2] = theta;
  state[3] = z1[1] + eps * c * theta_d;
  state[4] = z2[1] + eps * s * theta_d;
  state[5] = theta_d;
  const T x_dd = z1[2] + eps * (-s * theta_d * theta_d + c * theta_dd);
  const T y_dd = z2[2] + eps * (c * theta_d * theta_d + s * theta_dd);
  input[0] = p.inertia_kg_m2 * theta_dd / p.r_m;
  input[1] = p.mass_kg * (-x_dd * s + (y_dd + g) * c);
}

/// A hover-to-hover PVTOL move: minimise int 1/2 (|x - x_f|_Q^2 + |u - u_hover|_R^2) dt
/// with the input bounds at every breakpoint; both end states met exactly.
struct PvtolPointToPointConfig {
  model::PvtolParams params{4.0, 0.0475, 0.25, 9.8, 0.0};  // c = 0: the flat map is exact
  double x0_m = 0.0, y0_m = 0.0;  // start hover
  double xf_m = 2.0, yf_m = 1.0;  // end hover
  double horizon_s = 4.0;
  int num_breakpoints = 20;
  model::BSplineSpec spline{7, 4, 5};    // p = 13 per output
  Eigen::Matrix<double, 6, 1> q_diag = (Eigen::Matrix<double, 6, 1>() << 1, 1, 1, 0.1, 0.1, 0.1).finished();
  Eigen::Vector2d r_diag{1.0, 1.0};
  Eigen::Vector2d u_lower{-5.0, 0.0};   // [N]
  Eigen::Vector2d u_upper{5.0, 60.0};   // [N]
  std::string Validate() const;
};

/// Throws std::invalid_argument on an invalid config.
ntg::OcpProblem MakePvtolPointToPoint(const PvtolPointToPointConfig& config);

/// Regulation to hover at the origin from a hover at (x0, y0), unconstrained:
///   min int 1/2 (|x|_Q^2 + |u - u_hover|_R^2) dt + 1/2 |x(T)|_P^2
/// with x(0) eliminated and x(T) free. The default spline (order 6, 5 intervals, C4,
/// 10 coefficients per output, 4 fixed by the start) leaves 12 variables.
struct PvtolRegulationConfig {
  model::PvtolParams params{4.0, 0.0475, 0.25, 9.8, 0.0};
  double x0_m = 1.0, y0_m = 0.5;
  double horizon_s = 3.0;
  int num_breakpoints = 16;
  model::BSplineSpec spline{6, 5, 5};
  Eigen::Matrix<double, 6, 1> q_diag = (Eigen::Matrix<double, 6, 1>() << 1, 1, 1, 0.1, 0.1, 0.1).finished();
  Eigen::Vector2d r_diag{1.0, 1.0};
  Eigen::Matrix<double, 6, 1> p_diag = (Eigen::Matrix<double, 6, 1>() << 10, 10, 10, 1, 1, 1).finished();
  /// Declare the flat entries the costs are nonlinear in (NonlinearFlatMask). Off: the
  /// problem as a user writes it, the solver finds the structure itself.
  bool declare_structure = true;
  std::string Validate() const;
};
/// Throws std::invalid_argument on an invalid config.
ntg::OcpProblem MakePvtolRegulation(const PvtolRegulationConfig& config);
/// Initial values of the two outputs for a start hover at (x0, y0) (z = (x, y + eps), at rest).
std::vector<std::vector<double>> PvtolHoverInitialValues(const PvtolRegulationConfig& config, double x0_m,
                                                         double y0_m);
/// A cold guess: both outputs constant at the start hover.
std::vector<Eigen::VectorXd> PvtolRegulationGuess(const PvtolRegulationConfig& config);
/// A cold guess: each output linear from start to end.
std::vector<Eigen::VectorXd> PvtolLinearGuess(const PvtolPointToPointConfig& config);

}  // namespace harrier::examples
