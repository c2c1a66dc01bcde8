#include "harrier/io_bridge/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace harrier::io_bridge {
namespace {

using model::InputVector;
using model::kStateDim;
using model::PositionVector;
using model::StateVector;

std::string Bad(const std::string& field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

bool NonNegative(double v) { return std::isfinite(v) && v >= 0.0; }

double Quantize(double v, double step) { return step > 0.0 ? step * std::round(v / step) : v; }

}  // namespace

std::string SimConfig::Validate() const {
  const std::string fan_error = fan.Validate();
  if (!fan_error.empty()) return "fan." + fan_error;
  if (!std::isfinite(integration_rate_hz) || integration_rate_hz < 100.0)
    return Bad("integration_rate_hz", integration_rate_hz, "must be finite and >= 100");
  for (int i = 0; i < model::kInputDim; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!std::isfinite(u_min(i))) return Bad("u_min" + idx, u_min(i), "must be finite");
    if (!std::isfinite(u_max(i)) || !(u_max(i) > u_min(i)))
      return Bad("u_max" + idx, u_max(i), "must be finite and > u_min");
  }
  if (!std::isfinite(actuator_tau_s) || !(actuator_tau_s > 0.0))
    return Bad("actuator_tau_s", actuator_tau_s, "must be finite and > 0");
  // RK4 on the lag needs h / tau well inside its stability region (h/tau < 2.78).
  if (1.0 / integration_rate_hz > actuator_tau_s)
    return Bad("actuator_tau_s", actuator_tau_s, "must be >= 1 / integration_rate_hz");
  if (!NonNegative(position_noise_sigma_m))
    return Bad("position_noise_sigma_m", position_noise_sigma_m, "must be finite and >= 0");
  if (!NonNegative(theta_noise_sigma_rad))
    return Bad("theta_noise_sigma_rad", theta_noise_sigma_rad, "must be finite and >= 0");
  if (!NonNegative(position_quantum_m))
    return Bad("position_quantum_m", position_quantum_m, "must be finite and >= 0 (0: none)");
  if (!NonNegative(theta_quantum_rad))
    return Bad("theta_quantum_rad", theta_quantum_rad, "must be finite and >= 0 (0: none)");
  for (int i = 0; i < kStateDim; ++i) {
    if (!std::isfinite(initial_state(i)))
      return Bad("initial_state[" + std::to_string(i) + "]", initial_state(i), "must be finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(disturbance(i)))
      return Bad("disturbance[" + std::to_string(i) + "]", disturbance(i), "must be finite");
  }
  if (!std::isfinite(payload_at_s)) return Bad("payload_at_s", payload_at_s, "must be finite");
  if (!std::isfinite(payload_fraction) || payload_fraction <= -1.0 || payload_fraction > 10.0)
    return Bad("payload_fraction", payload_fraction, "must be in (-1, 10]");
  if (!std::isfinite(z_min_m)) return Bad("z_min_m", z_min_m, "must be finite");
  if (!std::isfinite(z_max_m) || !(z_max_m > z_min_m))
    return Bad("z_max_m", z_max_m, "must be finite and > z_min_m");
  if (initial_state(model::kZ) < z_min_m || initial_state(model::kZ) > z_max_m)
    return Bad("initial_state[1]", initial_state(model::kZ), "must lie in [z_min_m, z_max_m]");
  return {};
}

namespace {
const SimConfig& Validated(const SimConfig& config) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("Simulator(): " + error);
  return config;
}
}  // namespace

Simulator::Simulator(const SimConfig& config)
    : config_(Validated(config)),
      model_(config_.fan),
      q_(config_.initial_state),
      rng_(config_.seed) {
  u_c_ = model_.HoverInput().cwiseMax(config_.u_min).cwiseMin(config_.u_max);
  u_a_ = u_c_;
}

bool Simulator::SetCommand(const InputVector& u) {
  if (!u.allFinite()) return false;
  u_c_ = u.cwiseMax(config_.u_min).cwiseMin(config_.u_max);
  return true;
}

Simulator::PlantVector Simulator::PlantDerivative(const PlantVector& s) const {
  const StateVector q = s.head<kStateDim>();
  const InputVector u_a = s.tail<model::kInputDim>();
  const model::DuctedFanParams& p = model_.params();
  PlantVector ds;
  ds.head<kStateDim>() = model_.Derivative(q, u_a);
  ds(model::kXDot) += config_.disturbance(0) / p.mass_kg;
  ds(model::kZDot) += config_.disturbance(1) / p.mass_kg;
  ds(model::kThetaDot) += config_.disturbance(2) / p.inertia_kg_m2;
  ds.tail<model::kInputDim>() = (u_c_ - u_a) / config_.actuator_tau_s;
  return ds;
}

void Simulator::Rk4(double h_s) {
  PlantVector s;
  s << q_, u_a_;
  const PlantVector k1 = PlantDerivative(s);
  const PlantVector k2 = PlantDerivative(s + 0.5 * h_s * k1);
  const PlantVector k3 = PlantDerivative(s + 0.5 * h_s * k2);
  const PlantVector k4 = PlantDerivative(s + h_s * k3);
  s += (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  q_ = s.head<kStateDim>();
  u_a_ = s.tail<model::kInputDim>();
}

// Inelastic end stop of the stand; applied after each RK4 step (event location to within
// one integration step is plenty at 1 kHz).
void Simulator::ApplyStand() {
  if (q_(model::kZ) <= config_.z_min_m) {
    q_(model::kZ) = config_.z_min_m;
    q_(model::kZDot) = std::max(q_(model::kZDot), 0.0);
  } else if (q_(model::kZ) >= config_.z_max_m) {
    q_(model::kZ) = config_.z_max_m;
    q_(model::kZDot) = std::min(q_(model::kZDot), 0.0);
  }
}

bool Simulator::Step(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s < 0.0) return false;
  if (dt_s == 0.0) return true;
  // Equal sub-steps no longer than the integration period (the 1e-9 absorbs round-off so
  // a 1 ms step at 1 kHz is one sub-step).
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s * config_.integration_rate_hz - 1e-9)));
  const double h = dt_s / n;
  for (int i = 0; i < n; ++i) {
    Rk4(h);
    ApplyStand();
  }
  t_s_ += dt_s;
  if (!payload_on_ && config_.payload_at_s >= 0.0 && t_s_ >= config_.payload_at_s) {
    model::DuctedFanParams p = config_.fan;
    p.mass_kg *= 1.0 + config_.payload_fraction;
    p.mg_eff_n *= 1.0 + config_.payload_fraction;
    model_ = model::DuctedFan(p);
    payload_on_ = true;
  }
  return true;
}

PositionVector Simulator::Measure() {
  PositionVector y;
  y(0) = Quantize(q_(model::kX) + config_.position_noise_sigma_m * normal_(rng_),
                  config_.position_quantum_m);
  y(1) = Quantize(q_(model::kZ) + config_.position_noise_sigma_m * normal_(rng_),
                  config_.position_quantum_m);
  y(2) = Quantize(q_(model::kTheta) + config_.theta_noise_sigma_rad * normal_(rng_),
                  config_.theta_quantum_rad);
  return y;
}

}  // namespace harrier::io_bridge
