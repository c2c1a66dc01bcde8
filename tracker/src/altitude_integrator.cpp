#include "harrier/tracker/altitude_integrator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace harrier::tracker {
namespace {

std::string Bad(const char* field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

bool FiniteNonNegative(double v) { return std::isfinite(v) && v >= 0.0; }

}  // namespace

std::string AltitudeIntegratorConfig::Validate() const {
  if (!FiniteNonNegative(ki_n_per_m_s)) return Bad("ki_n_per_m_s", ki_n_per_m_s, "must be finite and >= 0");
  if (!(band_m > 0.0) || !std::isfinite(band_m)) return Bad("band_m", band_m, "must be finite and > 0");
  if (!FiniteNonNegative(max_force_n)) return Bad("max_force_n", max_force_n, "must be finite and >= 0");
  if (!(max_step_s > 0.0) || !std::isfinite(max_step_s)) {
    return Bad("max_step_s", max_step_s, "must be finite and > 0");
  }
  return {};
}

AltitudeIntegrator::AltitudeIntegrator(const AltitudeIntegratorConfig& config) : config_(config) {
  const std::string error = config_.Validate();
  if (!error.empty()) throw std::invalid_argument("AltitudeIntegrator(): " + error);
}

double AltitudeIntegrator::FxbCorrection(double theta_rad) const {
  if (!std::isfinite(theta_rad)) return 0.0;
  return std::max(0.0, std::sin(theta_rad)) * force_n_;
}

void AltitudeIntegrator::Update(double z_hat_m, double z_command_m, double dt_s,
                                const model::InputVector& u, const model::InputVector& u_min,
                                const model::InputVector& u_max) {
  if (!enabled() || !std::isfinite(z_hat_m) || !std::isfinite(z_command_m) ||
      !std::isfinite(dt_s) || dt_s <= 0.0) {
    return;
  }
  const double error = z_hat_m - z_command_m;  // > 0: below the commanded altitude
  if (std::abs(error) > config_.band_m) return;
  // Saturated F_Xb: the correction cannot act, so it must not grow further.
  if ((error > 0.0 && u(0) >= u_max(0)) || (error < 0.0 && u(0) <= u_min(0))) {
    ++held_at_limit_;
    return;
  }
  const double step = config_.ki_n_per_m_s * error * std::min(dt_s, config_.max_step_s);
  force_n_ = std::clamp(force_n_ + step, -config_.max_force_n, config_.max_force_n);
}

}  // namespace harrier::tracker
