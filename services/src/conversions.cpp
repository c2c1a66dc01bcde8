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

}  // namespace harrier::services
