#include "harrier/tracker/tracker.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <stdexcept>
#include <utility>

namespace harrier::tracker {

std::unique_ptr<TwoDofController> CustomizedController(const model::DuctedFanParams& params,
                                                       const TrackerConfig& base,
                                                       const model::Customization& c) {
  TrackerConfig tc = base;
  const auto narrow = [&](int i, const std::optional<model::InputBounds>& b) {
    if (!b) return;
    tc.u_min(i) = std::max(tc.u_min(i), b->min_n);
    tc.u_max(i) = std::min(tc.u_max(i), b->max_n);
  };
  narrow(model::kU0, c.fxb_bounds);
  narrow(model::kU1, c.fzb_bounds);
  return std::make_unique<TwoDofController>(model::DuctedFan(model::Customized(params, c)), tc);
}

Tracker::Tracker(const TrackerNodeConfig& config)
    : config_(config),
      controller_(std::make_unique<TwoDofController>(model::DuctedFan(config.params), config.law)),
      modes_(config.params, config.modes),
      arming_(config.arming),
      integral_(config.integral),
      release_input_(model::DuctedFan(config.params).HoverInput()) {
  if (const std::string bad = config.arena.Validate(); !bad.empty()) {
    throw std::invalid_argument("Tracker(): config.arena." + bad);
  }
  if (config.target_x_m || config.target_z_m) {
    const std::string bad =
        config.arena.CheckTarget(config.target_x_m.value_or(0.0), config.target_z_m.value_or(0.0));
    if (!bad.empty()) throw std::invalid_argument("Tracker(): config.target: " + bad);
    modes_.SetHoverTarget(config.target_x_m.value_or(0.0), config.target_z_m.value_or(0.0));
  }
}

std::string Tracker::SetHoverTarget(double x_m, double z_m) {
  std::string bad = config_.arena.CheckTarget(x_m, z_m);
  if (bad.empty()) modes_.SetHoverTarget(x_m, z_m);
  return bad;
}

TrajectoryUpdate Tracker::OnTrajectory(TrajectorySample sample) {
  TrajectoryUpdate update = modes_.OnTrajectory(std::move(sample));
  if (update.refused) {
    ++stats_.trajectories_refused;
  } else {
    arming_.OnTrajectory();
  }
  return update;
}

std::optional<CustomizationOutcome> Tracker::OnPlannerStatus(const model::PlannerReport& report,
                                                             bool ready) {
  arming_.OnPlannerStatus(report.planner, ready, report.received_ns);
  if (!config_.customization_from_planners) return std::nullopt;
  follower_.OnReport(report);
  return AdoptDue(report.received_ns);
}

std::optional<CustomizationOutcome> Tracker::OnCustomizationReceived(
    const model::Customization& c, const std::string& conversion_error, int64_t now_ns,
    const std::string& source) {
  if (config_.customization_from_planners) {
    if (!conversion_error.empty()) return std::nullopt;  // the planners refuse it, and say why
    follower_.OnVersion(c, source);
    return AdoptDue(now_ns);
  }
  std::string reason;
  switch (model::CheckVersion(in_force_.version != 0 ? &in_force_ : nullptr, c, &reason)) {
    case model::VersionVerdict::kRepeat:
      return std::nullopt;
    case model::VersionVerdict::kRefused: {
      CustomizationOutcome out;
      out.kind = CustomizationOutcome::Kind::kRefused;
      out.version = c.version;
      out.in_force = in_force_.version;
      out.reason = reason;
      return out;
    }
    case model::VersionVerdict::kNew:
      break;
  }
  return OnCustomization(c, conversion_error);
}

std::optional<CustomizationOutcome> Tracker::AdoptDue(int64_t now_ns) {
  const std::optional<model::Customization> due = follower_.Due(now_ns);
  if (!due) return std::nullopt;
  follower_.Settled(due->version);
  return OnCustomization(*due);
}

CustomizationOutcome Tracker::OnCustomization(const model::Customization& c,
                                              const std::string& conversion_error) {
  CustomizationOutcome out;
  out.version = c.version;
  out.in_force = in_force_.version;
  if (c.version == in_force_.version) return out;
  out.reason = conversion_error.empty()
                   ? model::Validate(c, last_x_hat_(model::kX), last_x_hat_(model::kZ))
                   : conversion_error;
  if (out.reason.empty() && model::SameCondition(c, in_force_)) {
    in_force_ = c;
    out.kind = CustomizationOutcome::Kind::kKept;
    out.in_force = c.version;
    return out;
  }
  if (out.reason.empty()) {
    try {
      const auto start = std::chrono::steady_clock::now();
      controller_ = CustomizedController(config_.params, config_.law, c);
      out.rebuild_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      modes_.SetModel(model::Customized(config_.params, c));
      in_force_ = c;
      out.kind = CustomizationOutcome::Kind::kRebuilt;
      out.in_force = c.version;
      return out;
    } catch (const std::exception& e) {
      out.reason = e.what();
    }
  }
  out.kind = CustomizationOutcome::Kind::kRefused;
  return out;
}

std::optional<PlantCommand> Tracker::OnEstimate(const EstimateSample& estimate, int64_t receive_ns,
                                                int64_t now_ns) {
  if (!arming_.Armed(receive_ns)) return std::nullopt;  // the watchdog tick says why
  const model::StateVector& x_hat = estimate.x_hat;
  PlantCommand cmd;
  const ReferenceChoice choice = modes_.OnState(receive_ns, now_ns, *controller_, &x_hat);
  cmd.change = choice.change;
  if (choice.change) integral_.Reset();
  last_x_hat_ = x_hat;
  cmd.u = controller_->Compute(x_hat, choice.reference, integral_.FxbCorrection(x_hat(model::kTheta)));
  const double dt_s = last_sample_ns_ == 0
                          ? 0.0
                          : 1e-9 * static_cast<double>(estimate.sample_time_ns - last_sample_ns_);
  last_sample_ns_ = estimate.sample_time_ns;
  // Toward the hover target, or in forward flight the plan's altitude.
  const double z_command =
      choice.reference.forward_flight ? choice.reference.x_d(model::kZ) : modes_.target_z_m();
  const TrackerConfig& limits = controller_->config();
  integral_.Update(x_hat(model::kZ), z_command, dt_s, cmd.u, limits.u_min, limits.u_max);
  cmd.mode = modes_.mode();
  cmd.x_d = choice.reference.x_d;
  cmd.u_d = choice.reference.u_d;
  cmd.trajectory_source = choice.trajectory_source;
  cmd.trajectory_seq = choice.trajectory_seq;
  cmd.measurement_stamp_ns = estimate.measurement_stamp_ns;
  last_measurement_stamp_ns_ = estimate.measurement_stamp_ns;
  last_trajectory_source_ = cmd.trajectory_source;
  last_trajectory_seq_ = cmd.trajectory_seq;
  cmd.first = !commanded_;
  commanded_ = true;
  ++stats_.commands;
  return cmd;
}

std::optional<PlantCommand> Tracker::OnWatchdogTick(int64_t now_ns) {
  if (!arming_.Armed(now_ns)) return std::nullopt;
  std::optional<ModeChange> change;
  if (!modes_.OnWatchdogTick(now_ns, &change)) return std::nullopt;
  if (change) integral_.Reset();
  PlantCommand cmd;
  // A release carries the hover input only for whoever plots it: io_bridge ignores it.
  cmd.u = release_input_;
  cmd.mode = modes_.mode();
  cmd.release = true;
  cmd.measurement_stamp_ns = last_measurement_stamp_ns_;
  // The trajectory the last command flew: the traces attribute a release to its owner.
  cmd.trajectory_source = last_trajectory_source_;
  cmd.trajectory_seq = last_trajectory_seq_;
  cmd.change = change;
  ++stats_.releases;
  return cmd;
}

TrackerStats Tracker::stats() const {
  TrackerStats s = stats_;
  s.owner_changes = modes_.owner_changes();
  s.integral_force_n = integral_.force_n();
  s.integral_held_at_limit = integral_.held_at_limit();
  return s;
}

}  // namespace harrier::tracker
