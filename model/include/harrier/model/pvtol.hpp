#pragma once
// Planar vectored-thrust aircraft (PVTOL), paper eq. (3), with python-control's linear
// damping c (its pvtol example):
//
//   m x''     = f1 cos(theta) - f2 sin(theta) - c x'
//   m y''     = f1 sin(theta) + f2 cos(theta) - m g - c y'
//   J theta'' = r f1
//
// State (x, y, theta, x', y', theta') with y UP; input u = (f1, f2) [N].
// Flat outputs, eq. (4) (exact for c = 0):
//   z1 = x - eps sin(theta),  z2 = y + eps cos(theta),  eps = J / (m r)
// and eq. (5): z1'' cos(theta) + (z2'' + g) sin(theta) = 0.
#include <string>

#include "harrier/model/types.hpp"

namespace harrier::model {

struct PvtolParams {
  double mass_kg = 4.0;          // m
  double inertia_kg_m2 = 0.0475; // J
  double r_m = 0.25;             // r
  double g_m_s2 = 9.8;           // g
  double damping_n_s_m = 0.05;   // c (python-control); the flat maps assume c = 0

  std::string Validate() const;
  double Epsilon() const { return inertia_kg_m2 / (mass_kg * r_m); }
};

/// Flat output z_j and its derivatives: column j, row d = d-th time derivative (d = 0..4).
using FlatOutputs = Eigen::Matrix<double, 5, 2>;

/// State and input recovered from the flat outputs.
struct FlatState {
  StateVector state;
  InputVector input;
};

class Pvtol {
 public:
  explicit Pvtol(const PvtolParams& params = {});
  const PvtolParams& params() const { return params_; }

  StateVector Derivative(const StateVector& q, const InputVector& u) const;
  Linearization Linearize(const StateVector& q, const InputVector& u) const;
  static StateVector HoverState(double x_m, double y_m);
  InputVector HoverInput() const;  // (0, m g)

  /// Forward flat map: (z, z', ..., z'''') from the state, the input and its first two
  /// derivatives (eq. 4 differentiated along the c = 0 dynamics).
  FlatOutputs FlatForward(const StateVector& q, const InputVector& u, const InputVector& u_dot,
                          const InputVector& u_ddot) const;
  /// Reverse flat map: state and input from (z, ..., z''''), eq. (5) solved on the branch
  /// a = f2 / m - eps theta'^2 > 0 (thrust up around hover), theta = atan2(-z1'', z2'' + g)
  /// in (-pi, pi]. Singular where z'' = (0, -g) (a = 0).
  FlatState FlatReverse(const FlatOutputs& z) const;

 private:
  PvtolParams params_;
};

}  // namespace harrier::model
