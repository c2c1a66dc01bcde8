#include "harrier/planner/forward_flight_planner.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "harrier/model/ducted_fan_trajectory.hpp"
#include "harrier/planner/plan_gate.hpp"

namespace harrier::planner {
namespace {

int64_t SecondsToNs(double s) { return static_cast<int64_t>(s * 1e9); }

const ForwardFlightPlannerConfig& Validated(const ForwardFlightPlannerConfig& c) {
  const std::string e = c.Validate();
  if (!e.empty()) throw std::invalid_argument("ForwardFlightPlanner(): config." + e);
  return c;
}

}  // namespace

std::string ForwardFlightPlannerConfig::Validate() const {
  if (!std::isfinite(replan_period_s) || !(replan_period_s > 0.0))
    return "replan_period_s = " + std::to_string(replan_period_s) + ": must be finite and > 0";
  if (!std::isfinite(max_state_age_s) || !(max_state_age_s > 0.0))
    return "max_state_age_s = " + std::to_string(max_state_age_s) + ": must be finite and > 0";
  if (max_attempts < 1) return "max_attempts = " + std::to_string(max_attempts) + ": must be >= 1";
  const std::string e = mpc.Validate();
  return e.empty() ? e : "mpc." + e;
}

ForwardFlightPlanner::ForwardFlightPlanner(const ForwardFlightPlannerConfig& config, int64_t epoch_ns)
    : config_(Validated(config)),
      mpc_(config_.mpc),
      epoch_ns_(epoch_ns),
      replan_period_ns_(SecondsToNs(config_.replan_period_s)),
      max_state_age_ns_(SecondsToNs(config_.max_state_age_s)) {}

void ForwardFlightPlanner::Leave() {
  retry_ = true;
  attempts_ = 0;
  held_.reset();
  unreachable_.reset();
  last_plan_.reset();
  mpc_.Reset();
}

namespace {
bool Same(const ForwardFlightCommand& a, const ForwardFlightCommand& b) {
  return a.velocity_mps == b.velocity_mps && a.z_m == b.z_m;
}
}  // namespace

ForwardFlightCommand ForwardFlightPlanner::Effective(const ForwardFlightCommand& command) const {
  return unreachable_ && held_ && Same(command, *unreachable_) ? *held_ : command;
}

bool ForwardFlightPlanner::Due(const ForwardFlightCommand& command, int64_t now_ns) const {
  return retry_ || injecting_ || !Same(Effective(command), last_command_) ||
         now_ns - last_plan_t0_ns_ >= replan_period_ns_;
}

PlanStep ForwardFlightPlanner::Step(const std::optional<Estimate>& estimate,
                                    const ForwardFlightCommand& requested, int64_t now_ns,
                                    const RecedingHorizonPlanner::PublishCheck& check) {
  PlanStep step;
  if (!estimate) return step;
  if (unreachable_ && !Same(requested, *unreachable_)) unreachable_.reset();  // a new command
  const ForwardFlightCommand command = Effective(requested);
  if (!Due(command, now_ns)) {
    step.outcome = StepOutcome::kNotDue;
    return step;
  }
  step.t0_ns = estimate->sample_time_ns;
  if (TooOld(step.t0_ns, now_ns, max_state_age_ns_)) {
    ++counters_.skipped_stale;
    step.outcome = StepOutcome::kStaleEstimate;
    return step;
  }
  // The previous plan's input at t0, flying on steadily past its end (the input tie's
  // source when it is on).
  model::InputVector u_prev(config_.mpc.params.mg_eff_n, 0.0);
  if (last_plan_) {
    const double tau = std::max(0.0, 1e-9 * static_cast<double>(step.t0_ns - last_plan_t0_ns_));
    u_prev = model::EvaluateDuctedFanTrajectory(config_.mpc.params, last_plan_->trajectory,
                                                std::min(tau, last_plan_->trajectory.horizon_s))
                 .input;
  }
  const double t0_s = 1e-9 * static_cast<double>(step.t0_ns - epoch_ns_);
  step.solution = mpc_.Solve(t0_s, estimate->x, u_prev, command);
  ++counters_.solves;
  if (!Same(command, last_command_)) attempts_ = 0;
  last_command_ = command;
  if (!PassGate(injecting_, check, false, &step.solution)) {
    ++counters_.failures;
    retry_ = true;
    step.keep_plan = !injecting_ && last_plan_.has_value();
    step.outcome = StepOutcome::kFailed;
    if (!injecting_ && held_ && !Same(command, *held_) && ++attempts_ >= config_.max_attempts) {
      unreachable_ = command;  // hold the plan in force's command from the next step on
      attempts_ = 0;
    }
    return step;
  }
  retry_ = false;
  attempts_ = 0;
  held_ = command;
  last_plan_ = step.solution;
  last_plan_t0_ns_ = step.t0_ns;
  ++counters_.published;
  step.outcome = StepOutcome::kPublish;
  return step;
}

}  // namespace harrier::planner
