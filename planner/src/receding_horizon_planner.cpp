#include "harrier/planner/receding_horizon_planner.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_trajectory.hpp"

namespace harrier::planner {
namespace {

int64_t SecondsToNs(double s) { return static_cast<int64_t>(s * 1e9); }

}  // namespace

std::string RecedingHorizonConfig::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (warmup_solves < 0) {
    return "warmup_solves = " + std::to_string(warmup_solves) + ": must be >= 0";
  }
  if (!positive(max_state_age_s)) {
    return "max_state_age_s = " + std::to_string(max_state_age_s) + ": must be > 0";
  }
  if (!positive(max_result_delay_s)) {
    return "max_result_delay_s = " + std::to_string(max_result_delay_s) + ": must be > 0";
  }
  if (!positive(rewarm_after_stall_s)) {
    return "rewarm_after_stall_s = " + std::to_string(rewarm_after_stall_s) + ": must be > 0";
  }
  const std::string mpc_error = mpc.Validate();
  if (!mpc_error.empty()) return "mpc." + mpc_error;
  return {};
}

namespace {

const RecedingHorizonConfig& Validated(const RecedingHorizonConfig& config) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("RecedingHorizonPlanner(): config." + error);
  return config;
}

}  // namespace

RecedingHorizonPlanner::RecedingHorizonPlanner(const RecedingHorizonConfig& config,
                                               int64_t epoch_ns, Clock clock)
    : config_(Validated(config)),
      mpc_(config_.mpc),
      epoch_ns_(epoch_ns),
      clock_(std::move(clock)),
      hover_input_(model::DuctedFan(config_.mpc.params).HoverInput()),
      max_state_age_ns_(SecondsToNs(config_.max_state_age_s)),
      max_result_age_ns_(SecondsToNs(config_.max_state_age_s) + SecondsToNs(config_.max_result_delay_s)) {
  if (!clock_) throw std::invalid_argument("RecedingHorizonPlanner(): no clock");
}

std::string RecedingHorizonPlanner::Reconfigure(const HoverMpcConfig& config) {
  try {
    HoverMpc next(config);  // validates; throws std::invalid_argument on a bad config
    const model::InputVector hover = model::DuctedFan(config.params).HoverInput();
    mpc_ = std::move(next);
    config_.mpc = config;
    hover_input_ = hover;
    return {};
  } catch (const std::exception& e) {
    return e.what();
  }
}

void RecedingHorizonPlanner::StopPublishing() {
  publishing_ = false;
  consecutive_ok_ = 0;
}

bool RecedingHorizonPlanner::OnLoopStart(double since_last_s) {
  if (!(since_last_s > config_.rewarm_after_stall_s)) return false;
  StopPublishing();
  return true;
}

bool RecedingHorizonPlanner::SetInjectedFailure(bool on) {
  if (on == injecting_) return false;
  injecting_ = on;
  if (!on) consecutive_ok_ = 0;
  return true;
}

model::InputVector RecedingHorizonPlanner::PreviousInput(int64_t t0_ns) const {
  if (!last_plan_) return hover_input_;
  const double tau = 1e-9 * static_cast<double>(t0_ns - last_plan_t0_ns_);
  if (tau < 0.0 || tau > last_plan_->trajectory.horizon_s) return hover_input_;
  return model::EvaluateDuctedFanTrajectory(config_.mpc.params, last_plan_->trajectory, tau).input;
}

PlanStep RecedingHorizonPlanner::Step(const std::optional<Estimate>& estimate,
                                      const HoverTarget& target, int64_t now_ns,
                                      const PublishCheck& check) {
  PlanStep step;
  if (!estimate) return step;
  step.t0_ns = estimate->sample_time_ns;
  if (TooOld(step.t0_ns, now_ns, max_state_age_ns_)) {
    ++counters_.skipped_stale;
    step.outcome = StepOutcome::kStaleEstimate;
    return step;
  }
  const double t0_s = 1e-9 * static_cast<double>(step.t0_ns - epoch_ns_);
  const model::InputVector u_prev = PreviousInput(step.t0_ns);
  step.solution = config_.real_time_iterations ? mpc_.SolveRealTime(t0_s, estimate->x, u_prev, target)
                                               : mpc_.Solve(t0_s, estimate->x, u_prev, target);
  PlannerSolution& solution = step.solution;
  std::string error;
  bool checked = false;  // the publish check passed already
  if (solution.ok() && solution.real_time && !injecting_ && check) {
    checked = check(solution, &error);
    if (!checked) {
      // One iteration meets the rows only to first order: converge from its plan instead.
      const double iteration_s = solution.solve_time_s;
      solution = mpc_.Solve(t0_s, estimate->x, u_prev, target);
      solution.solve_time_s += iteration_s;
    }
  }
  ++counters_.solves;
  counters_.real_time += solution.real_time ? 1 : 0;
  counters_.cold_checks += solution.cold_checked ? 1 : 0;
  counters_.cold_kept += solution.cold_kept ? 1 : 0;
  // The solve's own clock would not include a stop of the process, so the bound is on the
  // result's age.
  const bool stale_result = TooOld(step.t0_ns, clock_(), max_result_age_ns_);
  PassGate(injecting_, check, checked, &solution);
  if (solution.ok() && stale_result) {
    ++counters_.dropped_stale;
    StopPublishing();
    step.outcome = StepOutcome::kDroppedStale;
  } else if (!solution.ok()) {
    ++counters_.failures;
    consecutive_ok_ = 0;
    step.outcome = StepOutcome::kFailed;
  } else {
    ++consecutive_ok_;
    last_plan_ = solution;
    last_plan_t0_ns_ = step.t0_ns;
    if (!publishing_ && consecutive_ok_ >= static_cast<uint64_t>(config_.warmup_solves)) {
      publishing_ = true;
      step.started_publishing = true;
    }
    step.outcome = publishing_ ? StepOutcome::kPublish : StepOutcome::kWarmingUp;
    if (publishing_) ++counters_.published;
  }
  return step;
}

double RecedingHorizonPlanner::Prepare(int64_t next_t0_ns) {
  if (!config_.real_time_iterations) return 0.0;
  const auto prep = mpc_.PrepareRealTime(1e-9 * static_cast<double>(next_t0_ns - epoch_ns_));
  if (prep.status != ntg::NtgStatus::kConverged) return 0.0;
  ++counters_.preparations;
  return prep.time_s;
}

KeepAlive::KeepAlive(double period_s, double max_plan_age_s)
    : period_ns_(SecondsToNs(period_s)), max_plan_age_ns_(SecondsToNs(max_plan_age_s)) {
  if (!(period_s > 0.0) || !(max_plan_age_s > 0.0)) {
    throw std::invalid_argument("KeepAlive(): period_s and max_plan_age_s must be > 0");
  }
}

void KeepAlive::Published(int64_t plan_t0_ns, int64_t now_ns, double extra_age_s) {
  valid_ = true;
  extra_age_ns_ = std::isfinite(extra_age_s) && extra_age_s > 0.0 ? SecondsToNs(extra_age_s) : 0;
  plan_t0_ns_ = plan_t0_ns;
  last_publish_ns_ = now_ns;
}

bool KeepAlive::Due(int64_t now_ns) {
  if (!valid_ || now_ns - last_publish_ns_ < period_ns_) return false;
  if (now_ns - plan_t0_ns_ > max_plan_age_ns_ + extra_age_ns_) {
    valid_ = false;  // the solver is stuck: let the deadline hand over
    return false;
  }
  last_publish_ns_ = now_ns;
  ++republished_;
  return true;
}

}  // namespace harrier::planner
