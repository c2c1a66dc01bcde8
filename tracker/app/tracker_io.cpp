#include "tracker_io.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/services/conversions.hpp"
#include "harrier/services/trajectory_conversions.hpp"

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

msg::ControlMode ModeMsg(Mode mode) {
  if (mode == Mode::kTrajectory) return msg::CONTROL_MODE_TRAJECTORY;
  return mode == Mode::kWatchdog ? msg::CONTROL_MODE_WATCHDOG : msg::CONTROL_MODE_HOVER;
}

}  // namespace

TrackerNodeConfig TrackerNodeConfigFrom(const config::Tracker& config, int min_ready_planners) {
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
  c.arming.min_ready_planners =
      min_ready_planners >= 0 ? min_ready_planners : static_cast<int>(config.min_ready_planners());
  if (config.has_target_x_m() || config.has_target_z_m()) {
    c.target_x_m = config.target_x_m();
    c.target_z_m = config.target_z_m();
  }
  return c;
}

void ToMsg(const PlantCommand& c, msg::Command* out) {
  services::ToMsg(c.u, out);
  out->mode(ModeMsg(c.mode));
  out->measurement_stamp_ns(c.measurement_stamp_ns);
  out->trajectory_source(c.trajectory_source);
  out->trajectory_seq(c.trajectory_seq);
  std::copy(c.x_d.data(), c.x_d.data() + model::kStateDim, out->reference_state().begin());
  std::copy(c.u_d.data(), c.u_d.data() + model::kInputDim, out->reference_input().begin());
  if (c.change) spdlog::info("mode {} -> {}: {}", ToString(c.change->from), ToString(c.change->to), c.change->why);
}

void Log(const CustomizationOutcome& o, const Tracker& tracker) {
  using Kind = CustomizationOutcome::Kind;
  const TrackerConfig& law = tracker.controller().config();
  if (o.kind == Kind::kKept) {
    spdlog::info("customization {} in force: condition unchanged, control law kept", o.version);
  } else if (o.kind == Kind::kRebuilt) {
    spdlog::info("customization {} in force: mass {} kg, F_Xb in [{}, {}] N, F_Zb in [{}, {}] N "
                 "(law rebuilt in {:.2f} ms)", o.version,
                 model::Customized(tracker.config().params, tracker.customization()).mass_kg,
                 law.u_min(0), law.u_max(0), law.u_min(1), law.u_max(1), o.rebuild_ms);
  } else if (o.kind == Kind::kRefused) {
    spdlog::warn("customization {} refused ({} stays in force): {}", o.version, o.in_force, o.reason);
  }
}

void Log(const TrajectoryUpdate& u, const msg::Trajectory& t, uint64_t refused, bool allow) {
  if (u.refused && allow) {
    spdlog::warn("refused trajectory {} from '{}': its plan started {:.0f} ms before it arrived "
                 "(max_plan_age_s) ({} refused in all)", t.header().seq(), t.header().source(),
                 u.plan_age_ms, refused);
  } else if (u.owner_changed) {
    spdlog::warn("trajectory owner {} -> {}: {:.1f} ms since the last sample of {}",
                 u.previous_source, t.header().source(), u.since_previous_ms, u.previous_source);
  } else if (u.first) {
    spdlog::info("first trajectory, from {}", t.header().source());
  }
}

bool FromMsg(const msg::Trajectory& t, int64_t receive_ns, TrajectorySample* out, std::string* error) {
  if (!services::FromMsg(t, &out->spline, error)) return false;
  out->t_start_ns = t.t_start_ns();
  out->received_ns = receive_ns;
  out->source = t.header().source().to_string();
  out->seq = t.header().seq();
  out->forward_flight = t.kind() == msg::TRAJECTORY_KIND_FORWARD_FLIGHT;
  out->stands_for_s = std::isfinite(t.stands_for_s()) ? std::clamp(t.stands_for_s(), 0.0, 10.0) : 0.0;
  return true;
}

void LogLaw(const TwoDofController& law) {
  std::ostringstream gain;
  gain << law.hover_gain();
  spdlog::info("hover LQR gain K =\n{}", gain.str());
  if (const GainGrid& grid = law.forward_flight_gains(); !grid.gains.empty()) {
    spdlog::info("forward flight gains: {} x {} points over theta [{:.2f}, {:.2f}] rad, x' [{}, {}] "
                 "m/s, every closed loop stable (worst Re {:.4f} 1/s)", grid.theta_points,
                 grid.velocity_points, grid.theta_min, grid.theta_max, grid.velocity_min,
                 grid.velocity_max, grid.worst_closed_loop_real);
  }
}

void LogArmed(const Tracker& tracker, int64_t now_ns) {
  if (tracker.config().arming.min_ready_planners <= 0) return;
  std::string names;
  for (const std::string& n : tracker.ReadyPlanners(now_ns)) names += (names.empty() ? "" : ", ") + n;
  spdlog::info("commanding the plant: {} ready", names);
}
void LogRefused(const msg::Trajectory& t, const std::string& error, uint64_t refused) {
  spdlog::warn("refused trajectory {} from '{}': {} ({} refused in all)", t.header().seq(),
               t.header().source(), error, refused);
}

void Log(const TrackerStats& st) {
  spdlog::info("stopping: {} commands from estimates, {} releases (watchdog), {} trajectories "
               "refused, {} owner changes; altitude integral {:.3f} N ({} steps held at the "
               "thrust limit)", st.commands, st.releases, st.trajectories_refused, st.owner_changes,
               st.integral_force_n, st.integral_held_at_limit);
}
}  // namespace harrier::tracker
