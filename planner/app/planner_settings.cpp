#include "planner_settings.hpp"

#include <string>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"

namespace harrier::planner {
namespace {

constexpr double kDefaultMaxSolveTimeS = 0.2;  // planner_config.proto: max_solve_time_s
constexpr double kDefaultForwardSolveTimeS = 0.5;  // ForwardFlight.max_solve_time_s

ForwardFlightPlannerConfig ForwardFromConfig(const config::Planner& c, const HoverMpcConfig& mpc) {
  ForwardFlightPlannerConfig s;
  s.mpc.params = mpc.params;
  s.mpc.solver.constraint_tolerance = mpc.solver.constraint_tolerance;
  const config::ForwardFlight& f = c.forward_flight();
  if (f.has_replan_period_s()) s.replan_period_s = f.replan_period_s();
  if (f.has_num_breakpoints()) s.mpc.num_breakpoints = static_cast<int>(f.num_breakpoints());
  if (f.has_intermediate_points()) s.mpc.intermediate_points = static_cast<int>(f.intermediate_points());
  if (f.has_fxb_min_n()) s.mpc.fxb_min_n = f.fxb_min_n();
  if (f.has_fxb_max_n()) s.mpc.fxb_max_n = f.fxb_max_n();
  if (f.has_fzb_max_abs_n()) {
    s.mpc.fzb_min_n = -f.fzb_max_abs_n();
    s.mpc.fzb_max_n = f.fzb_max_abs_n();
  }
  if (f.has_max_velocity_mps()) s.mpc.max_velocity_mps = f.max_velocity_mps();
  if (f.has_max_z_excursion_m()) s.mpc.max_z_excursion_m = f.max_z_excursion_m();
  if (f.has_input_weight()) s.mpc.input_weight = f.input_weight();
  if (f.has_min_horizon_s()) s.mpc.min_horizon_s = f.min_horizon_s();
  if (f.has_tie_initial_input()) s.mpc.tie_initial_input = f.tie_initial_input();
  s.mpc.solver.max_solve_time_s = f.has_max_solve_time_s() ? f.max_solve_time_s() : kDefaultForwardSolveTimeS;
  if (c.has_max_state_age_s()) s.max_state_age_s = c.max_state_age_s();
  return s;
}

}  // namespace

NodeSettings FromConfig(const config::Planner& c) {
  NodeSettings s;
  HoverMpcConfig& mpc = s.core.hover.mpc;
  mpc.params = config::FromConfig(c.fan());
  if (c.has_horizon_s()) mpc.horizon_s = c.horizon_s();
  if (c.has_num_breakpoints()) mpc.num_breakpoints = static_cast<int>(c.num_breakpoints());
  if (c.has_spline_order()) mpc.spline.order = static_cast<int>(c.spline_order());
  if (c.has_spline_intervals()) mpc.spline.intervals = static_cast<int>(c.spline_intervals());
  if (c.has_spline_multiplicity()) mpc.spline.multiplicity = static_cast<int>(c.spline_multiplicity());
  if (c.has_intermediate_points()) mpc.intermediate_points = static_cast<int>(c.intermediate_points());
  mpc.q_diag = config::VectorOr<6>(c.q_diag(), mpc.q_diag);
  mpc.r_diag = config::VectorOr<2>(c.r_diag(), mpc.r_diag);
  if (c.has_clf_gamma()) mpc.clf_gamma = c.clf_gamma();
  if (c.has_terminal_cost() && !c.terminal_cost()) mpc.clf_gamma = 0.0;
  if (c.has_fxb_min_n()) mpc.fxb_min_n = c.fxb_min_n();
  if (c.has_fxb_max_n()) mpc.fxb_max_n = c.fxb_max_n();
  if (c.has_tie_initial_input()) mpc.tie_initial_input = c.tie_initial_input();
  if (c.has_constraint_tolerance()) mpc.solver.constraint_tolerance = c.constraint_tolerance();
  mpc.solver.max_solve_time_s = c.has_max_solve_time_s() ? c.max_solve_time_s() : kDefaultMaxSolveTimeS;
  if (c.has_cold_check_ratio()) mpc.cold_check_ratio = c.cold_check_ratio();
  if (c.has_cold_check_floor()) mpc.cold_check_floor = c.cold_check_floor();
  if (c.has_max_z_excursion_m()) mpc.max_z_excursion_m = c.max_z_excursion_m();
  if (c.has_fzb_max_abs_n()) {
    mpc.fzb_min_n = -c.fzb_max_abs_n();
    mpc.fzb_max_n = c.fzb_max_abs_n();
  }
  s.vehicle_id = c.vehicle_id();
  if (c.has_ownership_strength()) s.ownership_strength = c.ownership_strength();
  if (c.has_max_rate_hz()) s.max_rate_hz = c.max_rate_hz();
  if (c.has_warmup_solves()) s.core.hover.warmup_solves = static_cast<int>(c.warmup_solves());
  if (c.has_max_state_age_s()) s.core.hover.max_state_age_s = c.max_state_age_s();
  if (c.has_status_rate_hz()) s.status_rate_hz = c.status_rate_hz();
  if (c.has_rejoin_after_silence_s()) s.rejoin_after_silence_s = c.rejoin_after_silence_s();
  if (c.has_rejoin_after_stall_s()) {
    if (c.rejoin_after_stall_s() > 0.0 && c.rejoin_after_stall_s() < 0.05) {
      throw config::ConfigError("field 'rejoin_after_stall_s' = " +
                                std::to_string(c.rejoin_after_stall_s()) +
                                ": must be 0 (never) or at least 0.05 s (the keep-alive thread "
                                "that sees a freeze sleeps up to 5 ms at a time)");
    }
    s.rejoin_after_stall_s = c.rejoin_after_stall_s();
  }
  s.core.forward = ForwardFromConfig(c, mpc);
  if (c.has_failure_backoff_s()) s.failure_backoff_s = c.failure_backoff_s();
  s.core.hover.real_time_iterations = c.real_time_iterations();
  if (c.has_estimate_period_s()) s.estimate_period_s = c.estimate_period_s();
  if (c.has_rti_max_violation()) mpc.rti_max_violation = c.rti_max_violation();
  if (c.has_keepalive_period_s()) s.keepalive_period_s = c.keepalive_period_s();
  s.core.arena = config::FromConfig(c.arena());
  return s;
}

}  // namespace harrier::planner
