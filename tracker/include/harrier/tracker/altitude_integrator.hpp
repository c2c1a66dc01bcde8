#pragma once
// Integral action on altitude. The paper (sec. 5.2) notes that its stabilizing controller
// tracked z poorly because of unmodelled friction and that an integrator would correct it;
// the same holds for an unannounced payload. With the commanded altitude z_c (the hover
// target, or the forward flight altitude), z down:
//
//   F_i <- clamp(F_i + k_i (z_hat - z_c) dt, -F_max, F_max)   while |z_hat - z_c| <= band
//   F_Xb += max(0, sin(theta_hat)) F_i                          (the thrust's vertical share)
//
// Positive F_i (the vehicle sits below z_c) adds thrust. The band keeps a maneuver's
// transient out of the integral; outside it F_i is held. Anti-windup: F_i does not grow
// while F_Xb is saturated in the direction F_i pushes (conditional integration), and
// |F_i| <= F_max. The owner resets F_i on every mode change.
#include <cstdint>
#include <string>

#include "harrier/model/types.hpp"

namespace harrier::tracker {

struct AltitudeIntegratorConfig {
  double ki_n_per_m_s = 0.0;  // k_i; 0: off
  double band_m = 0.25;       // integrate only while |z_hat - z_c| <= band
  double max_force_n = 1.5;   // F_max
  double max_step_s = 0.05;   // a longer gap between estimates integrates this long at most

  /// Empty when valid, else "field = value: rule" for the first bad field.
  std::string Validate() const;
};

class AltitudeIntegrator {
 public:
  /// Throws std::invalid_argument("AltitudeIntegrator(): ...") on a bad config.
  explicit AltitudeIntegrator(const AltitudeIntegratorConfig& config);

  /// The correction to add to F_Xb at pitch theta_rad [N].
  double FxbCorrection(double theta_rad) const;

  /// Integrates one step of dt_s after the command u (already saturated to [u_min, u_max])
  /// was computed with the current correction. Non-finite inputs are ignored.
  void Update(double z_hat_m, double z_command_m, double dt_s, const model::InputVector& u,
              const model::InputVector& u_min, const model::InputVector& u_max);

  void Reset() { force_n_ = 0.0; }
  bool enabled() const { return config_.ki_n_per_m_s > 0.0; }
  double force_n() const { return force_n_; }
  /// Steps not integrated because F_Xb was saturated in the direction of the error.
  uint64_t held_at_limit() const { return held_at_limit_; }

 private:
  AltitudeIntegratorConfig config_;
  double force_n_ = 0.0;
  uint64_t held_at_limit_ = 0;
};

}  // namespace harrier::tracker
