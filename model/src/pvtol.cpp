#include "harrier/model/pvtol.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace harrier::model {
namespace {

std::string Bad(const char* field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

}  // namespace

std::string PvtolParams::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(mass_kg)) return Bad("mass_kg", mass_kg, "must be finite and > 0");
  if (!positive(inertia_kg_m2))
    return Bad("inertia_kg_m2", inertia_kg_m2, "must be finite and > 0");
  if (!positive(r_m)) return Bad("r_m", r_m, "must be finite and > 0");
  if (!positive(g_m_s2)) return Bad("g_m_s2", g_m_s2, "must be finite and > 0");
  if (!std::isfinite(damping_n_s_m) || damping_n_s_m < 0.0)
    return Bad("damping_n_s_m", damping_n_s_m, "must be finite and >= 0");
  return {};
}

Pvtol::Pvtol(const PvtolParams& params) : params_(params) {
  const std::string error = params_.Validate();
  if (!error.empty()) throw std::invalid_argument("Pvtol(): " + error);
}

StateVector Pvtol::Derivative(const StateVector& q, const InputVector& u) const {
  const PvtolParams& p = params_;
  const double s = std::sin(q(kTheta));
  const double c = std::cos(q(kTheta));
  StateVector dq;
  dq.head<3>() = q.tail<3>();
  dq(kXDot) = (u(kU0) * c - u(kU1) * s - p.damping_n_s_m * q(kXDot)) / p.mass_kg;
  dq(kZDot) = (u(kU0) * s + u(kU1) * c - p.damping_n_s_m * q(kZDot)) / p.mass_kg - p.g_m_s2;
  dq(kThetaDot) = p.r_m * u(kU0) / p.inertia_kg_m2;
  return dq;
}

Linearization Pvtol::Linearize(const StateVector& q, const InputVector& u) const {
  const PvtolParams& p = params_;
  const double s = std::sin(q(kTheta));
  const double c = std::cos(q(kTheta));
  const double inv_m = 1.0 / p.mass_kg;
  Linearization lin;
  lin.A.setZero();
  lin.B.setZero();
  lin.A.topRightCorner<3, 3>().setIdentity();
  lin.A(kXDot, kTheta) = inv_m * (-u(kU0) * s - u(kU1) * c);
  lin.A(kZDot, kTheta) = inv_m * (u(kU0) * c - u(kU1) * s);
  lin.A(kXDot, kXDot) = -inv_m * p.damping_n_s_m;
  lin.A(kZDot, kZDot) = -inv_m * p.damping_n_s_m;
  lin.B(kXDot, kU0) = inv_m * c;
  lin.B(kXDot, kU1) = -inv_m * s;
  lin.B(kZDot, kU0) = inv_m * s;
  lin.B(kZDot, kU1) = inv_m * c;
  lin.B(kThetaDot, kU0) = p.r_m / p.inertia_kg_m2;
  return lin;
}

StateVector Pvtol::HoverState(double x_m, double y_m) {
  StateVector q = StateVector::Zero();
  q(kX) = x_m;
  q(kZ) = y_m;
  return q;
}

InputVector Pvtol::HoverInput() const { return InputVector(0.0, params_.mass_kg * params_.g_m_s2); }

// With c = 0 and eps theta'' = f1 / m, eq. (4) differentiated twice gives
//   z'' + (0, g) = a e(theta),  e = (-sin, cos),  a = f2 / m - eps theta'^2,
// so with e' = theta' n, n = (-cos, -sin), n' = -theta' e:
//   z'''  = a' e + a theta' n
//   z'''' = (a'' - a theta'^2) e + (2 a' theta' + a theta'') n
// where a' = f2' / m - 2 eps theta' theta'', a'' = f2'' / m - 2 eps (theta''^2 + theta' theta''').
FlatOutputs Pvtol::FlatForward(const StateVector& q, const InputVector& u, const InputVector& u_dot,
                               const InputVector& u_ddot) const {
  const PvtolParams& p = params_;
  const double eps = p.Epsilon();
  const double th = q(kTheta);
  const double s = std::sin(th);
  const double c = std::cos(th);
  const Eigen::Vector2d e(-s, c);
  const Eigen::Vector2d n(-c, -s);
  const double w = q(kThetaDot);
  const double w_dot = p.r_m * u(kU0) / p.inertia_kg_m2;
  const double w_ddot = p.r_m * u_dot(kU0) / p.inertia_kg_m2;
  const double a = u(kU1) / p.mass_kg - eps * w * w;
  const double a_dot = u_dot(kU1) / p.mass_kg - 2.0 * eps * w * w_dot;
  const double a_ddot = u_ddot(kU1) / p.mass_kg - 2.0 * eps * (w_dot * w_dot + w * w_ddot);

  FlatOutputs z;
  z(0, 0) = q(kX) - eps * s;
  z(0, 1) = q(kZ) + eps * c;
  z(1, 0) = q(kXDot) - eps * c * w;
  z(1, 1) = q(kZDot) - eps * s * w;
  const Eigen::Vector2d acc = a * e - Eigen::Vector2d(0.0, p.g_m_s2);
  const Eigen::Vector2d jerk = a_dot * e + a * w * n;
  const Eigen::Vector2d snap = (a_ddot - a * w * w) * e + (2.0 * a_dot * w + a * w_dot) * n;
  z.row(2) = acc.transpose();
  z.row(3) = jerk.transpose();
  z.row(4) = snap.transpose();
  return z;
}

// Inverse of FlatForward: theta and a from z'' + (0, g) (positive-a branch), theta' from the
// n-component of z''', theta'' from the n-component of z'''' (see FlatForward).
FlatState Pvtol::FlatReverse(const FlatOutputs& z) const {
  const PvtolParams& p = params_;
  const double eps = p.Epsilon();
  const double w1 = z(2, 0);
  const double w2 = z(2, 1) + p.g_m_s2;
  const double th = std::atan2(-w1, w2);
  const double a = std::hypot(w1, w2);
  const double s = std::sin(th);
  const double c = std::cos(th);
  const Eigen::Vector2d e(-s, c);
  const Eigen::Vector2d n(-c, -s);
  const Eigen::Vector2d jerk = z.row(3).transpose();
  const Eigen::Vector2d snap = z.row(4).transpose();
  const double a_dot = jerk.dot(e);
  const double w = jerk.dot(n) / a;
  const double w_dot = (snap.dot(n) - 2.0 * a_dot * w) / a;

  FlatState out;
  out.state(kX) = z(0, 0) + eps * s;
  out.state(kZ) = z(0, 1) - eps * c;
  out.state(kTheta) = th;
  out.state(kXDot) = z(1, 0) + eps * c * w;
  out.state(kZDot) = z(1, 1) + eps * s * w;
  out.state(kThetaDot) = w;
  out.input(kU0) = p.inertia_kg_m2 * w_dot / p.r_m;
  out.input(kU1) = p.mass_kg * (a + eps * w * w);
  return out;
}

}  // namespace harrier::model
