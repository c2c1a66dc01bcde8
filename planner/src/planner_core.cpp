#include "harrier/planner/planner_core.hpp"

#include <stdexcept>
#include <utility>

#include "harrier/planner/plan_check.hpp"

namespace harrier::planner {
namespace {

// The bounds a forward flight plan is checked against on the fine grid (no environment:
// the forward flight problem has none).
HoverMpcConfig ForwardCheckConfig(const ForwardFlightConfig& f) {
  HoverMpcConfig c;
  c.params = f.params;
  c.fxb_min_n = f.fxb_min_n;
  c.fxb_max_n = f.fxb_max_n;
  c.fzb_min_n = f.fzb_min_n;
  c.fzb_max_n = f.fzb_max_n;
  return c;
}

// CheckPlan against `bounds`, then the caller's conversion.
RecedingHorizonPlanner::PublishCheck Checked(const HoverMpcConfig& bounds,
                                             const PlannerCore::Serializer& serialize) {
  return [&bounds, &serialize](const PlannerSolution& s, std::string* error) {
    const PlanCheck check = CheckPlan(bounds, s.trajectory);
    if (!check.ok) {
      *error = check.reason;
      return false;
    }
    return serialize(s, error);
  };
}

bool SameCommand(const ForwardFlightCommand& a, const ForwardFlightCommand& b) {
  return a.velocity_mps == b.velocity_mps && a.z_m == b.z_m;
}

}  // namespace

ForwardFlightPlannerConfig CustomizedForward(const ForwardFlightPlannerConfig& base,
                                             const model::Customization& c) {
  ForwardFlightPlannerConfig s = base;
  s.mpc.params = model::Customized(base.mpc.params, c);
  if (c.fxb_bounds) {
    s.mpc.fxb_min_n = c.fxb_bounds->min_n;
    s.mpc.fxb_max_n = c.fxb_bounds->max_n;
  }
  if (c.fzb_bounds) {
    s.mpc.fzb_min_n = c.fzb_bounds->min_n;
    s.mpc.fzb_max_n = c.fzb_bounds->max_n;
  }
  return s;
}

ModeSelector::Choice ModeSelector::Select(
    const MissionInput& mission, const std::string& hover_unavailable,
    const std::function<std::string(const ForwardFlightCommand&)>& validate) {
  Choice c;
  bool forward = mission.forward_flight;
  ForwardFlightCommand command = mission.command;
  if (!forward && forward_flight_ && !hover_unavailable.empty()) {
    c.hover_refused = hover_unavailable;
    forward = true;
    command = command_;
  }
  if (forward && (!forward_flight_ || !SameCommand(command, command_))) {
    // Under a customized condition some speeds may not be flyable: the last command goes
    // on, or hover when forward flight has not begun.
    const std::string bad = validate(command);
    if (!bad.empty()) {
      c.command_refused = bad;
      command = command_;
      forward = forward_flight_;
    }
  }
  if (forward) command_ = command;
  c.changed = forward != forward_flight_;
  forward_flight_ = forward;
  c.forward_flight = forward;
  c.command = command_;
  return c;
}

std::string ForwardFlightRefuses(const model::Customization& c) {
  if (!c.has_regions()) return {};
  return "forward flight does not enforce keep-out regions or altitude limits (version " +
         std::to_string(c.version) + " has them): clear them to fly forward";
}

std::string CheckMission(const PlannerCoreConfig& config, const MissionInput& mission,
                         const model::Customization* in_force) {
  if (!mission.has_mission) return {};
  std::string bad = config.arena.CheckTarget(mission.target.x_m, mission.target.z_m);
  if (!bad.empty() || !mission.forward_flight) return bad;
  if (in_force != nullptr && !(bad = ForwardFlightRefuses(*in_force)).empty()) return bad;
  bad = config.forward.mpc.ValidateCommand(mission.command);
  if (!bad.empty()) return "forward flight command." + bad;
  bad = config.arena.CheckAltitude(mission.command.z_m);
  return bad.empty() ? bad : "forward flight command: " + bad;
}

namespace {
const PlannerCoreConfig& Validated(const PlannerCoreConfig& c) {
  const std::string bad = c.arena.Validate();
  if (!bad.empty()) throw std::invalid_argument("PlannerCore(): config.arena." + bad);
  return c;
}
}  // namespace

PlannerCore::PlannerCore(const PlannerCoreConfig& config, int64_t epoch_ns, Clock clock)
    : config_(Validated(config)),
      clock_(std::move(clock)),
      hover_(config_.hover, epoch_ns, clock_),
      forward_(std::make_unique<ForwardFlightPlanner>(config_.forward, epoch_ns)) {}

bool PlannerCore::SetInjectedFailure(bool on) {
  forward_->SetInjectedFailure(on);
  return hover_.SetInjectedFailure(on);
}

PlannerCustomizationOutcome PlannerCore::OnCustomization(const model::Customization& c,
                                                         const Estimate& estimate) {
  PlannerCustomizationOutcome out;
  out.version = c.version;
  std::string reason;
  switch (model::CheckVersion(in_force_ ? &*in_force_ : nullptr, c, &reason)) {
    case model::VersionVerdict::kRepeat:
      return out;
    case model::VersionVerdict::kRefused:
      out.kind = PlannerCustomizationOutcome::Kind::kRefused;
      out.reason = reason;
      return out;
    case model::VersionVerdict::kNew:
      break;
  }
  const double x = estimate.x(model::kX), z = estimate.x(model::kZ);
  reason = model::Validate(c, x, z);
  if (reason.empty() && mode_.forward_flight() && c.has_regions()) {
    reason = "keep-out regions and altitude limits are enforced in hover only: refused in forward "
             "flight (send them in hover)";
  }
  std::unique_ptr<ForwardFlightPlanner> forward;
  if (reason.empty()) {
    try {
      forward = std::make_unique<ForwardFlightPlanner>(CustomizedForward(config_.forward, c), clock_());
      forward->SetInjectedFailure(hover_.injecting());
      if (mode_.forward_flight()) {
        const std::string bad = forward->config().mpc.ValidateCommand(mode_.command());
        if (!bad.empty()) reason = "forward flight command." + bad;
      }
    } catch (const std::invalid_argument& e) {
      reason = e.what();
    }
  }
  // Hover under the new version: required in hover; in forward flight a condition that
  // leaves no hover is applied to forward flight alone.
  std::string hover_reason;
  if (reason.empty()) {
    hover_reason = ValidateCustomization(config_.hover.mpc, c, x, z);
    if (hover_reason.empty()) hover_reason = hover_.Reconfigure(Customized(config_.hover.mpc, c));
    if (!hover_reason.empty() && !mode_.forward_flight()) reason = hover_reason;
  }
  if (!reason.empty()) {
    out.kind = PlannerCustomizationOutcome::Kind::kRefused;
    out.reason = reason;
    return out;
  }
  forward_ = std::move(forward);
  feasibility_.Applied(c.version);
  in_force_ = c;
  hover_unavailable_ = hover_reason;
  out.kind = PlannerCustomizationOutcome::Kind::kApplied;
  out.hover_unavailable = hover_reason;
  return out;
}

CoreStep PlannerCore::Step(const std::optional<Estimate>& estimate, const MissionInput& mission,
                           int64_t now_ns, const Serializer& serialize) {
  CoreStep out;
  out.mode = mode_.Select(mission, hover_unavailable_, [this](const ForwardFlightCommand& c) {
    if (abandoned_ && SameCommand(c, *abandoned_)) {
      return "no plan found for it in " + std::to_string(forward_->config().max_attempts) +
             " solves from hover: given up until another command";
    }
    abandoned_.reset();
    // A mission that came before the regions: forward flight waits until they are cleared.
    if (in_force_) {
      if (std::string bad = ForwardFlightRefuses(*in_force_); !bad.empty()) return bad;
    }
    return forward_->config().mpc.ValidateCommand(c);
  });
  // The hover target: the mission's. Before any mission, and after a forward flight command
  // refused from hover, the one in force goes on (where the vehicle was first seen if none
  // was flown yet), not the target a forward mission happens to carry.
  if (mission.has_mission && !mission.forward_flight) {
    hover_target_ = mission.target;
  } else if (!hover_target_ && estimate) {
    hover_target_ = HoverTarget{estimate->x(model::kX), estimate->x(model::kZ)};
    if (!mission.has_mission) out.hold_target_set = hover_target_;
  }
  const HoverTarget target = hover_target_.value_or(mission.target);
  if (out.mode.changed) {
    forward_->Leave();
    entry_failures_ = 0;
  }
  if (out.mode.forward_flight) {
    const HoverMpcConfig bounds = ForwardCheckConfig(forward_->config().mpc);
    const bool was_unreachable = forward_->unreachable().has_value();
    out.step = forward_->Step(estimate, out.mode.command, now_ns, Checked(bounds, serialize));
    out.forward_given_up = !was_unreachable && forward_->unreachable() && forward_->held();
    // Entering forward flight, no plan found: the vehicle is on the tracker's hover fallback
    // meanwhile, so after max_attempts give up and hover again (an injected failure is the
    // standby's to take over, not a reason).
    if (out.step.outcome == StepOutcome::kFailed && !forward_->held() && !hover_.injecting() &&
        ++entry_failures_ >= forward_->config().max_attempts) {
      abandoned_ = out.mode.command;
      entry_failures_ = 0;
      mode_.LeaveForwardFlight();
      forward_->Leave();
      out.forward_abandoned = true;
    }
    out.stands_for_s =
        forward_->config().replan_period_s + 2.0 * forward_->config().mpc.solver.max_solve_time_s;
  } else {
    out.step = hover_.Step(estimate, target, now_ns, Checked(hover_.mpc_config(), serialize));
  }
  const StepOutcome o = out.step.outcome;
  if (o == StepOutcome::kNoEstimate || o == StepOutcome::kStaleEstimate || o == StepOutcome::kNotDue) {
    return out;
  }
  const bool ready = o == StepOutcome::kPublish && !hover_.injecting();
  out.ready_changed = ready != ready_;
  ready_ = ready;
  if (!hover_.injecting()) {
    out.feasibility_changed = feasibility_.Solved(out.step.solution.ok(), out.step.solution.message);
  }
  return out;
}

}  // namespace harrier::planner
