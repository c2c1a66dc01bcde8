#pragma once
// NTG's classic van der Pol example (Milam, Mushambi and Murray, "A new computational
// approach to real-time trajectory generation for constrained mechanical systems", 2000;
// the example shipped with NTG):
//
//   min  1/2 int_0^T (x1^2 + x2^2 + u^2) dt,            T = 5 s
//   s.t. x1' = x2,  x2' = -x1 + (1 - x1^2) x2 + u
//        x1(0) = 1, x2(0) = 0                            (initial state, eliminated exactly)
//        a1 x1(T) + a2 x2(T) = b,  (a1, a2, b) = (-1, 1, 1)   (final constraint)
//
// Flat output z = x1 (one output, derivatives 0..2):
//   x1 = z,  x2 = z',  u = z'' + z - (1 - z^2) z'
// NTG's setting: 2 intervals, order 5, multiplicity 3 (p = 7 coefficients), 20 breakpoints.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "harrier/ntg/ocp.hpp"

namespace harrier::examples {

constexpr int kVanDerPolFlatDim = 3;  // (z, z', z'')

/// state (x1, x2) and input u from the flat vector (z, z', z'').
template <typename T>
void VanDerPolFromFlat(const T* z, T* state, T* input) {
  state[0] = z[0];
  state[1] = z[1];
  input[0] = z[2] + z[0] - (1.0 - z[0] * z[0]) * z[1];
}

/// The dynamics (x1', x2') of the state x for input u.
template <typename T>
void VanDerPolDynamics(const T* x, const T* u, T* x_dot) {
  x_dot[0] = x[1];
  x_dot[1] = -x[0] + (1.0 - x[0] * x[0]) * x[1] + u[0];
}

struct VanDerPolConfig {
  double horizon_s = 5.0;        // T [s]
  int num_breakpoints = 20;
  model::BSplineSpec spline{5, 2, 3};   // order 5, 2 intervals, multiplicity 3: p = 7
  double x1_0 = 1.0;             // x1(0)
  double x2_0 = 0.0;             // x2(0)
  double final_a1 = -1.0;        // a1 x1(T) + a2 x2(T) = b
  double final_a2 = 1.0;
  double final_b = 1.0;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

/// Throws std::invalid_argument("MakeVanDerPolProblem(): ...") on an invalid config.
ntg::OcpProblem MakeVanDerPolProblem(const VanDerPolConfig& config);
/// A cold guess: z constant at x1(0).
std::vector<Eigen::VectorXd> VanDerPolGuess(const VanDerPolConfig& config);

}  // namespace harrier::examples
