#include "harrier/services/conversions.hpp"

namespace harrier::services {

void ToMsg(const model::PositionVector& z, msg::Measurement* out) {
  out->x_m(z(0));
  out->z_m(z(1));
  out->theta_rad(z(2));
}

model::PositionVector FromMsg(const msg::Measurement& in) {
  return model::PositionVector(in.x_m(), in.z_m(), in.theta_rad());
}

void ToMsg(const model::InputVector& u, msg::Command* out) {
  out->f_xb_n(u(model::kU0));
  out->f_zb_n(u(model::kU1));
}

model::InputVector FromMsg(const msg::Command& in) {
  return model::InputVector(in.f_xb_n(), in.f_zb_n());
}

void ToMsg(const model::StateVector& x, const model::StateMatrix& covariance,
           msg::StateEstimate* out) {
  for (int i = 0; i < model::kStateDim; ++i) {
    out->state()[i] = x(i);
    for (int j = 0; j < model::kStateDim; ++j) {
      out->covariance()[i * model::kStateDim + j] = covariance(i, j);
    }
  }
}

model::StateVector FromMsg(const msg::StateEstimate& in) {
  model::StateVector x;
  for (int i = 0; i < model::kStateDim; ++i) x(i) = in.state()[i];
  return x;
}

model::StateMatrix CovarianceFromMsg(const msg::StateEstimate& in) {
  model::StateMatrix p;
  for (int i = 0; i < model::kStateDim; ++i) {
    for (int j = 0; j < model::kStateDim; ++j) p(i, j) = in.covariance()[i * model::kStateDim + j];
  }
  return p;
}

const char* ToString(msg::ControlMode mode) {
  switch (mode) {
    case msg::CONTROL_MODE_HOVER:
      return "hover";
    case msg::CONTROL_MODE_TRAJECTORY:
      return "trajectory";
    case msg::CONTROL_MODE_WATCHDOG:
      return "watchdog";
  }
  return "?";
}

model::DuctedFanParams FromConfig(const config::DuctedFan& c) {
  model::DuctedFanParams p;
  if (c.has_mass_kg()) p.mass_kg = c.mass_kg();
  if (c.has_inertia_kg_m2()) p.inertia_kg_m2 = c.inertia_kg_m2();
  if (c.has_r_f_m()) p.r_f_m = c.r_f_m();
  if (c.has_mg_eff_n()) p.mg_eff_n = c.mg_eff_n();
  if (c.has_rho_kg_m3()) p.rho_kg_m3 = c.rho_kg_m3();
  if (c.has_wing_area_m2()) p.wing_area_m2 = c.wing_area_m2();
  if (c.has_chord_m()) p.chord_m = c.chord_m();
  if (c.has_cl_alpha()) p.cl_alpha = c.cl_alpha();
  if (c.has_cd0()) p.cd0 = c.cd0();
  if (c.has_cd_alpha()) p.cd_alpha = c.cd_alpha();
  if (c.has_cm_alpha()) p.cm_alpha = c.cm_alpha();
  if (c.has_gyro_coeff()) p.gyro_coeff = c.gyro_coeff();
  return p;
}

}  // namespace harrier::services
