#include "harrier/model/ducted_fan.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "harrier/model/angle.hpp"

namespace harrier::model {
namespace {


std::string Bad(const char* field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

// Loads (F_Xa, F_Za, M_a) and their partials with respect to (theta, x', z'), column j.
struct AeroJacobian {
  Eigen::Vector3d loads;
  Eigen::Matrix3d d_loads;
};

AeroJacobian AeroWithJacobian(const DuctedFanParams& p, double theta, double x_dot, double z_dot) {
  const double s = std::sin(theta);
  const double c = std::cos(theta);
  const double a = s * x_dot + c * z_dot;  // V sin(alpha)
  const double b = c * x_dot - s * z_dot;  // V cos(alpha)
  const double v2 = x_dot * x_dot + z_dot * z_dot;
  const double k = 0.5 * p.rho_kg_m3 * p.wing_area_m2;
  const double lift = k * p.cl_alpha * a * b;
  const double drag = k * (p.cd0 * v2 + p.cd_alpha * a * a);
  const double moment = k * p.chord_m * p.cm_alpha * a * b;
  const double v_s = std::sqrt(v2 + kAeroSmoothingSpeed * kAeroSmoothingSpeed);
  const double f_x = (drag * x_dot - lift * z_dot) / v_s;
  const double f_z = (drag * z_dot + lift * x_dot) / v_s;

  // Partials of the intermediates w.r.t. (theta, x', z'): da/dtheta = b, db/dtheta = -a.
  const Eigen::RowVector3d da(b, s, c);
  const Eigen::RowVector3d db(-a, c, -s);
  const Eigen::RowVector3d dv2(0.0, 2.0 * x_dot, 2.0 * z_dot);
  const Eigen::RowVector3d dx(0.0, 1.0, 0.0);
  const Eigen::RowVector3d dz(0.0, 0.0, 1.0);
  const Eigen::RowVector3d d_lift = k * p.cl_alpha * (da * b + a * db);
  const Eigen::RowVector3d d_drag = k * (p.cd0 * dv2 + 2.0 * p.cd_alpha * a * da);
  const Eigen::RowVector3d d_moment = k * p.chord_m * p.cm_alpha * (da * b + a * db);
  const Eigen::RowVector3d dv_s = dv2 / (2.0 * v_s);

  AeroJacobian out;
  out.loads << f_x, f_z, moment;
  // Quotient rule on (numerator / v_s).
  out.d_loads.row(0) =
      (d_drag * x_dot + drag * dx - d_lift * z_dot - lift * dz) / v_s - f_x * dv_s / v_s;
  out.d_loads.row(1) =
      (d_drag * z_dot + drag * dz + d_lift * x_dot + lift * dx) / v_s - f_z * dv_s / v_s;
  out.d_loads.row(2) = d_moment;
  return out;
}

}  // namespace

std::string DuctedFanParams::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!positive(mass_kg)) return Bad("mass_kg", mass_kg, "must be finite and > 0");
  if (!positive(inertia_kg_m2))
    return Bad("inertia_kg_m2", inertia_kg_m2, "must be finite and > 0");
  if (!positive(r_f_m)) return Bad("r_f_m", r_f_m, "must be finite and > 0");
  if (!positive(mg_eff_n)) return Bad("mg_eff_n", mg_eff_n, "must be finite and > 0");
  if (!non_negative(rho_kg_m3)) return Bad("rho_kg_m3", rho_kg_m3, "must be finite and >= 0");
  if (!non_negative(wing_area_m2))
    return Bad("wing_area_m2", wing_area_m2, "must be finite and >= 0");
  if (!non_negative(chord_m)) return Bad("chord_m", chord_m, "must be finite and >= 0");
  if (!std::isfinite(cl_alpha)) return Bad("cl_alpha", cl_alpha, "must be finite");
  if (!non_negative(cd0)) return Bad("cd0", cd0, "must be finite and >= 0");
  // Drag must stay non-negative for every alpha: cd0 + cd_alpha sin^2 >= 0.
  if (!std::isfinite(cd_alpha) || cd0 + cd_alpha < 0.0)
    return Bad("cd_alpha", cd_alpha, "must be finite with cd0 + cd_alpha >= 0");
  if (!std::isfinite(cm_alpha)) return Bad("cm_alpha", cm_alpha, "must be finite");
  if (!std::isfinite(gyro_coeff)) return Bad("gyro_coeff", gyro_coeff, "must be finite");
  return {};
}

DuctedFan::DuctedFan(const DuctedFanParams& params) : params_(params) {
  const std::string error = params_.Validate();
  if (!error.empty()) throw std::invalid_argument("DuctedFan(): " + error);
}

StateVector DuctedFan::Derivative(const StateVector& q, const InputVector& u) const {
  StateVector dq;
  dq.head<3>() = q.tail<3>();
  dq.tail<3>() = DuctedFanAccelerations<double>(params_, q, u);
  return dq;
}

Linearization DuctedFan::Linearize(const StateVector& q, const InputVector& u) const {
  const DuctedFanParams& p = params_;
  const double s = std::sin(q(kTheta));
  const double c = std::cos(q(kTheta));
  const AeroJacobian aero = AeroWithJacobian(p, q(kTheta), q(kXDot), q(kZDot));
  // Columns of the aero partials, by state index.
  const int aero_state[3] = {kTheta, kXDot, kZDot};

  Linearization lin;
  lin.A.setZero();
  lin.B.setZero();
  lin.A.topRightCorner<3, 3>().setIdentity();

  const double inv_m = 1.0 / p.mass_kg;
  const double inv_j = 1.0 / p.inertia_kg_m2;
  for (int j = 0; j < 3; ++j) {
    lin.A(kXDot, aero_state[j]) -= inv_m * aero.d_loads(0, j);
    lin.A(kZDot, aero_state[j]) -= inv_m * aero.d_loads(1, j);
    lin.A(kThetaDot, aero_state[j]) += inv_j * aero.d_loads(2, j);
  }
  // Thrust rotation: d/dtheta of (u0 c + u1 s) and (-u0 s + u1 c).
  lin.A(kXDot, kTheta) += inv_m * (-u(kU0) * s + u(kU1) * c);
  lin.A(kZDot, kTheta) += inv_m * (-u(kU0) * c - u(kU1) * s);
  // Gyroscopic term -gyro x' cos(theta) / J.
  lin.A(kThetaDot, kTheta) += inv_j * p.gyro_coeff * q(kXDot) * s;
  lin.A(kThetaDot, kXDot) -= inv_j * p.gyro_coeff * c;

  lin.B(kXDot, kU0) = inv_m * c;
  lin.B(kXDot, kU1) = inv_m * s;
  lin.B(kZDot, kU0) = -inv_m * s;
  lin.B(kZDot, kU1) = inv_m * c;
  lin.B(kThetaDot, kU1) = inv_j * p.r_f_m;
  return lin;
}

StateVector DuctedFan::HoverState(double x_m, double z_m) {
  StateVector q = StateVector::Zero();
  q(kX) = x_m;
  q(kZ) = z_m;
  q(kTheta) = 0.5 * kPi;
  return q;
}

InputVector DuctedFan::HoverInput() const { return InputVector(params_.mg_eff_n, 0.0); }

Eigen::Vector3d DuctedFan::AeroLoads(const StateVector& q) const {
  return DuctedFanAeroLoads<double>(params_, q(kTheta), q(kXDot), q(kZDot));
}

}  // namespace harrier::model
