#include "harrier/io_bridge/hover_hold.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "harrier/model/angle.hpp"
#include "harrier/model/lqr.hpp"

namespace harrier::io_bridge {
namespace {

std::string Bad(const std::string& field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

const HoverHoldConfig& Validated(const HoverHoldConfig& config) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("HoverHold(): config." + error);
  return config;
}

}  // namespace

std::string HoverHoldConfig::Validate() const {
  for (int i = 0; i < model::kStateDim; ++i) {
    if (!std::isfinite(q_diag(i)) || q_diag(i) < 0.0) {
      return Bad("q_diag[" + std::to_string(i) + "]", q_diag(i), "must be finite and >= 0");
    }
  }
  for (int i = 0; i < model::kInputDim; ++i) {
    if (!Positive(r_diag(i))) {
      return Bad("r_diag[" + std::to_string(i) + "]", r_diag(i), "must be finite and > 0");
    }
    if (!std::isfinite(u_min(i)) || !std::isfinite(u_max(i)) || !(u_max(i) > u_min(i))) {
      return Bad("u_max[" + std::to_string(i) + "]", u_max(i), "must be finite and > u_min");
    }
  }
  if (!Positive(max_position_error_m)) {
    return Bad("max_position_error_m", max_position_error_m, "must be finite and > 0");
  }
  if (!Positive(brake_ramp_s)) return Bad("brake_ramp_s", brake_ramp_s, "must be finite and > 0");
  if (!Positive(max_pitch_rate_rad_s)) {
    return Bad("max_pitch_rate_rad_s", max_pitch_rate_rad_s, "must be finite and > 0");
  }
  if (!Positive(brake_deceleration_mps2)) {
    return Bad("brake_deceleration_mps2", brake_deceleration_mps2, "must be finite and > 0");
  }
  if (!std::isfinite(z_min_m) || !std::isfinite(z_max_m) || !(z_max_m > z_min_m)) {
    return Bad("z_max_m", z_max_m, "must be finite and > z_min_m");
  }
  if (!std::isfinite(z_margin_m) || z_margin_m < 0.0 || 2.0 * z_margin_m >= z_max_m - z_min_m) {
    return Bad("z_margin_m", z_margin_m, "must be >= 0 and leave part of the stand's travel");
  }
  if (!Positive(measurement_timeout_s)) {
    return Bad("measurement_timeout_s", measurement_timeout_s, "must be finite and > 0");
  }
  const std::string ekf_error = ekf.Validate();
  if (!ekf_error.empty()) return "ekf." + ekf_error;
  return {};
}

HoverHold::HoverHold(const HoverHoldConfig& config)
    : config_(Validated(config)), fan_(config_.fan), ekf_(fan_, config_.ekf) {
  hover_input_ = fan_.HoverInput();
  if ((hover_input_.array() < config_.u_min.array()).any() ||
      (hover_input_.array() > config_.u_max.array()).any()) {
    std::ostringstream os;
    os << "HoverHold(): the hover input (" << hover_input_.transpose()
       << ") N lies outside [u_min, u_max]: the vehicle cannot hover";
    throw std::invalid_argument(os.str());
  }
  const model::Linearization lin = fan_.Linearize(model::DuctedFan::HoverState(0.0, 0.0), hover_input_);
  const Eigen::MatrixXd Q = config_.q_diag.asDiagonal();
  const Eigen::MatrixXd R = config_.r_diag.asDiagonal();
  const model::CareResult care = model::SolveCare(lin.A, lin.B, Q, R);
  if (!care.ok) throw std::runtime_error("HoverHold(): the hover LQR failed: " + care.message);
  K_ = care.K;
  ekf_.SetInput(hover_input_);
  z_lo_ = config_.z_min_m + config_.z_margin_m;
  z_hi_ = config_.z_max_m - config_.z_margin_m;
}

void HoverHold::SetInput(const model::InputVector& u) { ekf_.SetInput(u); }

estimator::MeasurementStatus HoverHold::OnMeasurement(double t_s, const model::PositionVector& y) {
  // The stand bounds z: a reading beyond it (by more than the encoder could err) is a
  // glitch, and the first one would set the estimate the hold flies from.
  constexpr double kStandSlackM = 0.1;
  if (!(y(model::kZ) >= config_.z_min_m - kStandSlackM && y(model::kZ) <= config_.z_max_m + kStandSlackM)) {
    return std::isfinite(y(model::kZ)) ? estimator::MeasurementStatus::kRejectedGate
                                       : estimator::MeasurementStatus::kRejectedNonFinite;
  }
  const estimator::MeasurementStatus status = ekf_.Update(t_s, y);
  if (status == estimator::MeasurementStatus::kFused ||
      status == estimator::MeasurementStatus::kInitialized) {
    last_fused_t_s_ = t_s;
    fused_any_ = true;
  }
  return status;
}

bool HoverHold::Usable(double t_s) const {
  return fused_any_ && t_s - last_fused_t_s_ <= config_.measurement_timeout_s &&
         ekf_.state().allFinite();
}

HoverHold::Brake HoverHold::MakeBrake(double p0, double v0, double a0, double ramp_in_s,
                                      double ramp_out_s) const {
  Brake b;
  b.p0 = p0;
  b.v0 = v0;
  b.a0 = a0;
  b.ramp_in_s = ramp_in_s;
  b.ramp_out_s = ramp_out_s;
  // The velocity changes by (a0 + a1) ramp_in / 2 + a1 hold + a1 ramp_out / 2 = -v0 in all:
  // the a1 that needs no hold, else the limit and the hold it then takes.
  const double limit = config_.brake_deceleration_mps2;
  const double left = -v0 - 0.5 * a0 * ramp_in_s;
  const double a1 = left / (0.5 * (ramp_in_s + ramp_out_s));
  if (std::abs(a1) <= limit) {
    b.a1 = a1;
  } else {
    b.a1 = std::copysign(limit, a1);
    b.hold_s = left / b.a1 - 0.5 * (ramp_in_s + ramp_out_s);
  }
  double v = 0.0, a = 0.0;
  b.At(ramp_in_s + b.hold_s + ramp_out_s, &b.stop, &v, &a);
  return b;
}

double HoverHold::Attitude(double a_x, double a_z, double* thrust_n) const {
  const model::DuctedFanParams& fan = config_.fan;
  const double fx = fan.mass_kg * a_x;                 // F_Xb cos(theta)
  const double fz = fan.mg_eff_n - fan.mass_kg * a_z;  // F_Xb sin(theta)
  *thrust_n = std::hypot(fx, fz);
  return std::atan2(fz, fx);
}

void HoverHold::Brake::At(double tau, double* p, double* v, double* a) const {
  *p = p0;
  *v = v0;
  *a = a0;
  // Three segments of linear acceleration: a0 -> a1, a1, a1 -> 0.
  const double ends[3][3] = {{ramp_in_s, a0, a1}, {hold_s, a1, a1}, {ramp_out_s, a1, 0.0}};
  double left = tau;
  for (const auto& [duration, from, to] : ends) {
    const double d = std::min(left, duration);
    const double slope = duration > 0.0 ? (to - from) / duration : 0.0;
    *p += *v * d + from * d * d / 2.0 + slope * d * d * d / 6.0;
    *v += from * d + slope * d * d / 2.0;
    *a = from + slope * d;
    left -= d;
    if (left <= 0.0) return;
  }
  *v = 0.0;  // exactly at rest from here on
  *a = 0.0;
}

bool HoverHold::Engage(double t_s) {
  if (!Usable(t_s)) return false;
  ekf_.PredictTo(t_s);
  const model::StateVector& q = ekf_.state();
  // The acceleration the attitude and thrust give, without F_Zb: the reference's attitude
  // is the thrust's direction, so it must start from the vehicle's own (F_Zb's lateral push
  // taken as a tilt pitched the reference 14 deg off a vehicle upright under a 1 N command).
  const model::StateVector dq = fan_.Derivative(q, model::InputVector(ekf_.input()(0), 0.0));
  // The ramps: long enough that the attitude reference turns at most max_pitch_rate,
  // judged from the braking a1 each axis would take with the shortest ramps.
  const double ramp = config_.brake_ramp_s;
  const double limit = config_.brake_deceleration_mps2;
  const auto tentative = [&](double v) { return -std::clamp(v / ramp, -limit, limit); };
  double thrust = 0.0;
  const double theta0 = Attitude(dq(model::kXDot), dq(model::kZDot), &thrust);
  const double theta1 = Attitude(tentative(q(model::kXDot)), tentative(q(model::kZDot)), &thrust);
  const double rate = config_.max_pitch_rate_rad_s;
  const double ramp_in = std::max(ramp, std::abs(model::WrapAngle(theta1 - theta0)) / rate);
  const double ramp_out = std::max(ramp, std::abs(model::WrapAngle(theta1 - model::kPi / 2)) / rate);
  x_ = MakeBrake(q(model::kX), q(model::kXDot), dq(model::kXDot), ramp_in, ramp_out);
  z_ = MakeBrake(q(model::kZ), q(model::kZDot), dq(model::kZDot), ramp_in, ramp_out);
  engaged_t_s_ = t_s;
  engaged_ = true;
  return true;
}

HoverHold::Reference HoverHold::ReferenceAt(double t_s) const {
  const double tau = std::max(0.0, t_s - engaged_t_s_);
  Reference r;
  r.state.setZero();
  double ax = 0.0, az = 0.0;
  x_.At(tau, &r.state(model::kX), &r.state(model::kXDot), &ax);
  z_.At(tau, &r.state(model::kZ), &r.state(model::kZDot), &az);
  // The jerk, for the attitude's rate (a short difference of the exact profile).
  constexpr double kDt = 1e-4;
  double p = 0.0, v = 0.0, ax_next = 0.0, az_next = 0.0;
  x_.At(tau + kDt, &p, &v, &ax_next);
  z_.At(tau + kDt, &p, &v, &az_next);
  if (r.state(model::kZ) <= z_lo_ || r.state(model::kZ) >= z_hi_) {
    r.state(model::kZ) = std::clamp(r.state(model::kZ), z_lo_, z_hi_);
    r.state(model::kZDot) = 0.0;
    az = az_next = 0.0;
  }
  double thrust = 0.0, thrust_next = 0.0;
  r.state(model::kTheta) = Attitude(ax, az, &thrust);
  r.state(model::kThetaDot) =
      model::WrapAngle(Attitude(ax_next, az_next, &thrust_next) - r.state(model::kTheta)) / kDt;
  r.input = model::InputVector(thrust, 0.0);
  r.ax_mps2 = ax;
  r.az_mps2 = az;
  return r;
}

std::optional<model::InputVector> HoverHold::Command(double t_s) {
  if (!engaged_ || !Usable(t_s)) return std::nullopt;
  ekf_.PredictTo(t_s);
  const Reference r = ReferenceAt(t_s);
  model::StateVector e = r.state - ekf_.state();
  const double limit = config_.max_position_error_m;
  e(model::kX) = std::clamp(e(model::kX), -limit, limit);
  e(model::kZ) = std::clamp(e(model::kZ), -limit, limit);
  e(model::kTheta) = model::WrapAngle(e(model::kTheta));
  model::InputVector u = r.input + K_ * e;
  if (!u.allFinite()) return std::nullopt;
  return u.cwiseMax(config_.u_min).cwiseMin(config_.u_max);
}

}  // namespace harrier::io_bridge
