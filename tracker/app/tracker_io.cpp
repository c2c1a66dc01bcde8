#include "tracker_io.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "harrier/services/conversions.hpp"
#include "harrier/services/trajectory_conversions.hpp"

namespace harrier::tracker {
namespace {

msg::ControlMode ModeMsg(Mode mode) {
  if (mode == Mode::kTrajectory) return msg::CONTROL_MODE_TRAJECTORY;
  return mode == Mode::kWatchdog ? msg::CONTROL_MODE_WATCHDOG : msg::CONTROL_MODE_HOVER;
}

}  // namespace

void ToMsg(const PlantCommand& c, msg::Command* out) {
  services::ToMsg(c.u, out);
  out->mode(ModeMsg(c.mode));
  out->measurement_stamp_ns(c.measurement_stamp_ns);
  out->trajectory_source(c.trajectory_source);
  out->trajectory_seq(c.trajectory_seq);
  std::copy(c.x_d.data(), c.x_d.data() + model::kStateDim, out->reference_state().begin());
  std::copy(c.u_d.data(), c.u_d.data() + model::kInputDim, out->reference_input().begin());
}

void Log(const ModeChange& change) {
  spdlog::info("mode {} -> {}: {}", ToString(change.from), ToString(change.to), change.why);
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
