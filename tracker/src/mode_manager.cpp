#include "harrier/tracker/mode_manager.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "harrier/model/ducted_fan_trajectory.hpp"

namespace harrier::tracker {
namespace {

int64_t SecondsToNs(double s) { return static_cast<int64_t>(s * 1e9); }

}  // namespace

const char* ToString(Mode mode) {
  switch (mode) {
    case Mode::kHover:
      return "hover";
    case Mode::kTrajectory:
      return "trajectory";
    case Mode::kWatchdog:
      return "watchdog";
  }
  return "unknown";
}

std::string ModeManagerConfig::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(trajectory_timeout_s)) {
    return "trajectory_timeout_s = " + std::to_string(trajectory_timeout_s) + ": must be > 0";
  }
  if (!positive(max_plan_age_s)) {
    return "max_plan_age_s = " + std::to_string(max_plan_age_s) + ": must be > 0";
  }
  if (!positive(state_timeout_s)) {
    return "state_timeout_s = " + std::to_string(state_timeout_s) + ": must be > 0";
  }
  if (!positive(watchdog_late_after_s)) {
    return "watchdog_late_after_s = " + std::to_string(watchdog_late_after_s) + ": must be > 0";
  }
  if (!(hover_max_position_error_m > 0.0)) {
    return "hover_max_position_error_m = " + std::to_string(hover_max_position_error_m) +
           ": must be > 0";
  }
  return {};
}

ModeManager::ModeManager(const model::DuctedFanParams& params, const ModeManagerConfig& config)
    : params_(params),
      trajectory_timeout_ns_(SecondsToNs(config.trajectory_timeout_s)),
      max_plan_age_ns_(SecondsToNs(config.max_plan_age_s)),
      watchdog_late_after_ns_(SecondsToNs(config.watchdog_late_after_s)),
      state_silence_(SecondsToNs(config.state_timeout_s)),
      hover_max_error_m_(config.hover_max_position_error_m) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("ModeManager(): config." + error);
}

void ModeManager::SetHoverTarget(double x_m, double z_m) {
  target_x_m_ = x_m;
  target_z_m_ = z_m;
  has_target_ = true;
}

TrajectoryUpdate ModeManager::OnTrajectory(TrajectorySample sample) {
  TrajectoryUpdate update;
  update.plan_age_ms = 1e-6 * static_cast<double>(sample.received_ns - sample.t_start_ns);
  const int64_t allowed_ns =
      max_plan_age_ns_ + (sample.forward_flight ? SecondsToNs(sample.stands_for_s) : 0);
  if (sample.received_ns - sample.t_start_ns > allowed_ns) {
    update.refused = true;
    return update;
  }
  if (!trajectory_) {
    update.first = true;
  } else if (trajectory_->source != sample.source) {
    ++owner_changes_;
    update.owner_changed = true;
    update.previous_source = trajectory_->source;
    update.since_previous_ms = 1e-6 * static_cast<double>(sample.received_ns - trajectory_->received_ns);
  }
  trajectory_ = std::move(sample);
  return update;
}

std::optional<Reference> ModeManager::TrajectoryReference(int64_t now_ns,
                                                          const char** why_not) const {
  if (!trajectory_) {
    *why_not = "no trajectory";
    return std::nullopt;
  }
  if (now_ns - trajectory_->received_ns > trajectory_timeout_ns_) {
    *why_not = "trajectory stale (no new sample within trajectory_timeout_s)";
    return std::nullopt;
  }
  // Clocks of other hosts may run slightly ahead: never evaluate before the start.
  const double tau = std::max(0.0, 1e-9 * static_cast<double>(now_ns - trajectory_->t_start_ns));
  const double horizon_s = trajectory_->spline.horizon_s;
  if (tau > horizon_s && !trajectory_->forward_flight) {
    *why_not = "trajectory past its horizon";
    return std::nullopt;
  }
  model::DesiredPoint d =
      model::EvaluateDuctedFanTrajectory(params_, trajectory_->spline, std::min(tau, horizon_s));
  if (tau > horizon_s) {  // steady flight after a forward flight plan's end
    d.state(model::kX) += d.state(model::kXDot) * (tau - horizon_s);
  }
  if (!d.state.allFinite() || !d.input.allFinite()) {
    *why_not = "trajectory evaluates to non-finite values";
    return std::nullopt;
  }
  return Reference{d.state, d.input, /*inner_loop=*/true, trajectory_->forward_flight};
}

std::optional<ModeChange> ModeManager::SetMode(Mode next, const char* why) {
  if (next == mode_ && announced_) return std::nullopt;
  const ModeChange change{mode_, next, why};
  mode_ = next;
  announced_ = true;
  return change;
}

ReferenceChoice ModeManager::OnState(int64_t receive_ns, int64_t now_ns,
                                     const TwoDofController& controller,
                                     const model::StateVector* x_hat) {
  last_state_rx_ns_ = receive_ns;
  const bool have_position = x_hat != nullptr && std::isfinite((*x_hat)(model::kX)) &&
                             std::isfinite((*x_hat)(model::kZ));
  if (!has_target_ && have_position) SetHoverTarget((*x_hat)(model::kX), (*x_hat)(model::kZ));
  ReferenceChoice choice;
  const char* why_not = "";
  const std::optional<Reference> trajectory_ref = TrajectoryReference(now_ns, &why_not);
  if (trajectory_ref) {
    choice.change = SetMode(Mode::kTrajectory, "tracking the planner's trajectory");
    choice.reference = *trajectory_ref;
    choice.from_trajectory = true;
    choice.trajectory_source = trajectory_->source;
    choice.trajectory_seq = trajectory_->seq;
  } else {
    const bool was_tracking = mode_ == Mode::kTrajectory;
    choice.change = SetMode(Mode::kHover, why_not);
    if (was_tracking && trajectory_ && trajectory_->forward_flight && x_hat != nullptr &&
        std::isfinite((*x_hat)(model::kX))) {
      const Eigen::VectorXd z_end =
          trajectory_->spline.EvaluateOutput(1, trajectory_->spline.horizon_s, 0);
      SetHoverTarget((*x_hat)(model::kX), z_end(0));
    }
    double x_m = target_x_m_, z_m = target_z_m_;
    if (have_position) {
      const auto near = [&](double target, double at) {
        return std::clamp(target, at - hover_max_error_m_, at + hover_max_error_m_);
      };
      x_m = near(x_m, (*x_hat)(model::kX));
      z_m = near(z_m, (*x_hat)(model::kZ));
    }
    choice.reference = controller.HoverReference(x_m, z_m);
  }
  return choice;
}

bool ModeManager::OnWatchdogTick(int64_t now_ns, std::optional<ModeChange>* change) {
  const int64_t late_ns =
      last_wake_ns_ == 0 ? 0 : std::max<int64_t>(0, now_ns - last_wake_ns_ - watchdog_late_after_ns_);
  last_wake_ns_ = now_ns;
  state_silence_.OnWakeUp(now_ns, late_ns);
  if (!state_silence_.Silent(now_ns, last_state_rx_ns_, /*silent_before_first=*/false)) {
    return false;
  }
  *change = SetMode(Mode::kWatchdog, "no state estimate within the state timeout");
  return true;
}

}  // namespace harrier::tracker
