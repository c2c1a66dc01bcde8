#pragma once
// estimator configuration file -> EkfConfig: shared by the estimator process and the
// deterministic replay tool (tools/estimator_replay), so that both build the same filter.
#include "estimator_config.pb.h"
#include "harrier/config/model_config.hpp"
#include "harrier/estimator/ekf.hpp"

namespace harrier::estimator {

/// Library defaults overridden by the fields present in `c`.
inline EkfConfig EkfConfigFromProto(const config::Estimator& c) {
  EkfConfig e;
  if (c.has_position_sigma_m()) e.position_sigma_m = c.position_sigma_m();
  if (c.has_theta_sigma_rad()) e.theta_sigma_rad = c.theta_sigma_rad();
  if (c.has_linear_accel_psd_m2_s3()) e.linear_accel_psd_m2_s3 = c.linear_accel_psd_m2_s3();
  if (c.has_angular_accel_psd_rad2_s3()) e.angular_accel_psd_rad2_s3 = c.angular_accel_psd_rad2_s3();
  if (c.has_initial_position_sigma_m()) e.initial_position_sigma_m = c.initial_position_sigma_m();
  if (c.has_initial_theta_sigma_rad()) e.initial_theta_sigma_rad = c.initial_theta_sigma_rad();
  if (c.has_initial_velocity_sigma_m_s()) e.initial_velocity_sigma_m_s = c.initial_velocity_sigma_m_s();
  if (c.has_initial_rate_sigma_rad_s()) e.initial_rate_sigma_rad_s = c.initial_rate_sigma_rad_s();
  if (c.has_gate_chi2()) e.gate_chi2 = c.gate_chi2();
  if (c.has_max_prediction_step_s()) e.max_prediction_step_s = c.max_prediction_step_s();
  if (c.has_max_gap_s()) e.max_gap_s = c.max_gap_s();
  if (c.has_max_consecutive_rejections()) {
    e.max_consecutive_rejections = static_cast<int>(c.max_consecutive_rejections());
  }
  e.u_min = config::VectorOr<2>(c.u_min_n(), e.u_min);
  e.u_max = config::VectorOr<2>(c.u_max_n(), e.u_max);
  return e;
}

}  // namespace harrier::estimator
