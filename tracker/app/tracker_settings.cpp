#include "tracker_settings.hpp"

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"

namespace harrier::tracker {
namespace {

TrackerConfig LawFrom(const config::Tracker& config) {
  TrackerConfig tc;
  tc.q_diag = config::VectorOr<6>(config.q_diag(), tc.q_diag);
  tc.r_diag = config::VectorOr<2>(config.r_diag(), tc.r_diag);
  tc.u_min = config::VectorOr<2>(config.u_min_n(), tc.u_min);
  tc.u_max = config::VectorOr<2>(config.u_max_n(), tc.u_max);
  if (config.has_gain_schedule_span_rad()) tc.gain_schedule_span_rad = config.gain_schedule_span_rad();
  if (config.has_gain_schedule_points()) {
    tc.gain_schedule_points = static_cast<int>(config.gain_schedule_points());
  }
  if (config.has_theta_kp_n_per_rad()) tc.theta_kp_n_per_rad = config.theta_kp_n_per_rad();
  if (config.has_theta_kd_n_s_per_rad()) tc.theta_kd_n_s_per_rad = config.theta_kd_n_s_per_rad();
  if (config.has_forward_flight()) {
    const config::ForwardFlightGains& f = config.forward_flight();
    ForwardFlightGainsConfig& ff = tc.forward_flight;
    ff.enabled = true;
    ff.q_diag = config::VectorOr<6>(f.q_diag(), ff.q_diag);
    ff.r_diag = config::VectorOr<2>(f.r_diag(), ff.r_diag);
    if (f.has_z_weight_per_mps()) ff.z_weight_per_mps = f.z_weight_per_mps();
    if (f.has_theta_min_rad()) ff.theta_min_rad = f.theta_min_rad();
    if (f.has_theta_max_rad()) ff.theta_max_rad = f.theta_max_rad();
    if (f.has_theta_points()) ff.theta_points = static_cast<int>(f.theta_points());
    if (f.has_velocity_min_mps()) ff.velocity_min_mps = f.velocity_min_mps();
    if (f.has_velocity_max_mps()) ff.velocity_max_mps = f.velocity_max_mps();
    if (f.has_velocity_points()) ff.velocity_points = static_cast<int>(f.velocity_points());
  }
  return tc;
}

}  // namespace

TrackerNodeConfig TrackerNodeConfigFrom(const config::Tracker& config) {
  TrackerNodeConfig c;
  c.params = config::FromConfig(config.fan());
  c.law = LawFrom(config);
  ModeManagerConfig& mc = c.modes;
  if (config.has_trajectory_timeout_s()) mc.trajectory_timeout_s = config.trajectory_timeout_s();
  if (config.has_max_plan_age_s()) mc.max_plan_age_s = config.max_plan_age_s();
  if (config.has_state_timeout_s()) mc.state_timeout_s = config.state_timeout_s();
  if (config.has_hover_max_position_error_m()) {
    mc.hover_max_position_error_m = config.hover_max_position_error_m();
  }
  AltitudeIntegratorConfig& ic = c.integral;
  if (config.has_altitude_ki_n_per_m_s()) ic.ki_n_per_m_s = config.altitude_ki_n_per_m_s();
  if (config.has_altitude_integral_band_m()) ic.band_m = config.altitude_integral_band_m();
  if (config.has_altitude_integral_max_n()) ic.max_force_n = config.altitude_integral_max_n();
  c.arming.min_ready_planners = static_cast<int>(config.min_ready_planners());
  c.customization_from_planners = config.customization_from_planners();
  if (config.has_target_x_m() || config.has_target_z_m()) {
    c.target_x_m = config.target_x_m();
    c.target_z_m = config.target_z_m();
  }
  c.arena = config::FromConfig(config.arena());
  return c;
}

}  // namespace harrier::tracker
