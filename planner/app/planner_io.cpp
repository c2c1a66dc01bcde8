#include "planner_io.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <string>

namespace harrier::planner {

std::string MissionFromMsg(const msg::Mission& m, const PlannerCoreConfig& core,
                           const model::Customization* in_force, MissionInput* out) {
  MissionInput mission;
  mission.has_mission = true;
  mission.target = HoverTarget{m.target_x_m(), m.target_z_m()};
  mission.forward_flight = m.mode() == msg::MISSION_MODE_FORWARD_FLIGHT;
  if (mission.forward_flight) {
    mission.command = ForwardFlightCommand{m.forward_velocity_mps(), m.forward_z_m()};
  }
  const std::string bad = CheckMission(core, mission, in_force);
  if (bad.empty()) *out = mission;
  return bad;
}

msg::SolveStatus ToMsgStatus(ntg::NtgStatus status) {
  switch (status) {
    case ntg::NtgStatus::kConverged:
      return msg::SOLVE_STATUS_CONVERGED;
    case ntg::NtgStatus::kMaxIterations:
      return msg::SOLVE_STATUS_NOT_CONVERGED;
    case ntg::NtgStatus::kTimeLimit:
      return msg::SOLVE_STATUS_TIME_LIMIT;
    default:
      return msg::SOLVE_STATUS_FAILED;
  }
}

void LogSettings(const NodeSettings& settings) {
  const HoverMpcConfig& mpc = settings.core.hover.mpc;
  spdlog::info("horizon {:.2f} s, {} breakpoints, order {} x {} intervals (C{}), CLF gamma {}, "
               "F_Xb in [{}, {}] N, strength {}, {}",
               mpc.horizon_s, mpc.num_breakpoints, mpc.spline.order, mpc.spline.intervals,
               mpc.spline.multiplicity - 1, mpc.clf_gamma, mpc.fxb_min_n, mpc.fxb_max_n,
               settings.ownership_strength,
               settings.core.hover.real_time_iterations
                   ? std::string("one real-time iteration per estimate")
                   : fmt::format("full solves, cap {:.0f} Hz", settings.max_rate_hz));
}

void LogMission(uint32_t mission_id, const MissionInput& mission) {
  if (mission.forward_flight) {
    spdlog::info("mission {}: forward flight at {:.2f} m/s, z {:.3f} m", mission_id,
                 mission.command.velocity_mps, mission.command.z_m);
  } else {
    spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", mission_id, mission.target.x_m,
                 mission.target.z_m);
  }
}

void LogApplied(const PlannerCustomizationOutcome& o, const PlannerCore& core) {
  if (!o.hover_unavailable.empty()) {
    spdlog::warn("customization {}: applied to forward flight; hover unavailable under it: {}",
                 o.version, o.hover_unavailable);
  }
  const HoverMpcConfig& c = core.hover().mpc_config();
  spdlog::info("customization {} in force: horizon {:.2f} s, F_Xb in [{}, {}] N, mass {} kg, "
               "{} circles, {} boxes",
               o.version, c.horizon_s, c.fxb_min_n, c.fxb_max_n, c.params.mass_kg,
               c.circles.size(), c.boxes.size());
}

void LogMode(const CoreStep& step, int64_t now_ns, services::LogThrottle* refusals) {
  if (step.hold_target_set) {
    spdlog::info("no mission yet: holding where the vehicle is, ({:.3f}, {:.3f}) m",
                 step.hold_target_set->x_m, step.hold_target_set->z_m);
  }
  const ModeSelector::Choice& m = step.mode;
  if (!m.hover_refused.empty() && refusals->Allow(now_ns)) {
    spdlog::warn("hover mission not flown (forward flight at {:.2f} m/s goes on): {}",
                 m.command.velocity_mps, m.hover_refused);
  }
  if (!m.command_refused.empty() && refusals->Allow(now_ns)) {
    if (m.forward_flight) {
      spdlog::warn("forward flight command not flown ({:.2f} m/s goes on): {}", m.command.velocity_mps,
                   m.command_refused);
    } else {
      spdlog::warn("forward flight command not flown (hover goes on): {}", m.command_refused);
    }
  }
  if (m.changed) {
    spdlog::info(m.forward_flight ? "entering the forward flight mode" : "leaving the forward flight mode");
  }
}

void LogStep(const CoreStep& core_step, const PlannerCore& core, int64_t now_ns,
             services::LogThrottle* failures) {
  const PlanStep& step = core_step.step;
  const PlannerSolution& solution = step.solution;
  const bool forward = core_step.mode.forward_flight;
  if (core_step.forward_abandoned) {
    spdlog::warn("forward flight to {:.2f} m/s, z {:.3f} m given up after {} failed solves with no "
                 "forward plan in force: hovering again until another command",
                 core_step.mode.command.velocity_mps, core_step.mode.command.z_m,
                 core.forward().config().max_attempts);
  }
  if (core_step.forward_given_up) {
    const ForwardFlightPlanner& f = core.forward();
    spdlog::warn("forward flight to {:.2f} m/s, z {:.3f} m given up after {} failed solves: holding "
                 "{:.2f} m/s, z {:.3f} m",
                 core_step.mode.command.velocity_mps, core_step.mode.command.z_m, f.config().max_attempts,
                 f.held()->velocity_mps, f.held()->z_m);
  }
  if (forward && (step.outcome == StepOutcome::kPublish || step.outcome == StepOutcome::kFailed)) {
    const ForwardFlightCommand& flown = core.forward().last_command();
    spdlog::info("forward flight plan to {:.2f} m/s, z {:.3f} m: {} T {:.2f} s, {:.1f} ms, {} SQP "
                 "iterations{}",
                 flown.velocity_mps, flown.z_m, ToString(solution.status), solution.trajectory.horizon_s,
                 1e3 * solution.solve_time_s, solution.outer_iterations, solution.warm_started ? " (warm)" : "");
  }
  if (core_step.feasibility_changed && core.feasibility().unflyable()) {
    spdlog::warn("customization {}: no converged solve since it was applied: {}",
                 core.feasibility().version(), core.feasibility().reason());
  }
  if (step.outcome == StepOutcome::kFailed) {
    uint64_t held = 0;
    if (failures->Allow(now_ns, &held)) {
      const PlannerCounters& counters = core.counters();
      spdlog::warn("{}solve {} not published: {} ({}); {} failures in all ({} not logged)",
                   forward ? "forward flight " : "", counters.solves, ToString(solution.status),
                   solution.message, counters.failures, held);
    }
  }
  if (step.started_publishing) {
    spdlog::info("warmed up after {} converged solves ({:.2f} ms last): publishing",
                 core.hover().consecutive_ok(), 1e3 * solution.solve_time_s);
  }
}

void LogStopping(const PlannerCore& core, const NodeTotals& t) {
  const PlannerCounters& n = core.hover().counters();
  spdlog::info("stopping: hover {} solves, {} failures, {} published (+{} keep-alive), {} status "
               "samples, {} skipped on stale state, {} stale results dropped, {} Lyapunov checks "
               "({} cold plans kept); solve time p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms",
               n.solves, n.failures, n.published, t.keepalive_republished, t.status_published,
               n.skipped_stale, n.dropped_stale, n.cold_checks, n.cold_kept, t.solve_ms.Percentile(50),
               t.solve_ms.Percentile(99), t.solve_ms.Max());
  spdlog::info("loop time beyond the solves: p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms over {} "
               "iterations", t.overhead_ms.Percentile(50), t.overhead_ms.Percentile(99),
               t.overhead_ms.Max(), t.overhead_ms.count());
  if (core.config().hover.real_time_iterations) {
    spdlog::info("real-time iterations: {} estimates received, {} plans of one iteration of {} steps, "
                 "{} preparations (p50 {:.3f} ms, p99 {:.3f} ms)",
                 t.estimates, n.real_time, n.solves, n.preparations, t.prepare_ms.Percentile(50),
                 t.prepare_ms.Percentile(99));
  }
  const PlannerCounters& f = core.forward().counters();
  if (f.solves > 0) {
    spdlog::info("forward flight (since the last customization): {} solves, {} failures, {} published",
                 f.solves, f.failures, f.published);
  }
}

}  // namespace harrier::planner
