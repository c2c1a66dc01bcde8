// tracker: the 2-DOF control law (paper Fig. 1). Runs once per state estimate, on the DDS
// listener thread, and publishes the command at once. The reference is the owning
// planner's trajectory evaluated at wall-clock time (paper Fig. 7: the part consumed by
// computation is skipped), with the gain schedule K(theta_d) (forward flight plans: the
// schedule over (theta_d, x'_d), sec. 5.2) and the inner theta PD loop;
// hover LQR at the mission target when there is no trajectory, or it is stale or past
// its horizon. While estimates are missing a watchdog publishes releases (mode WATCHDOG):
// control passes to io_bridge's hover hold on its own measurements, at once, rather than
// the tracker flying open loop on an estimate it no longer has. The altitude integral (altitude_integrator.hpp) adds to F_Xb and starts again
// from zero on every mode change. A customization's condition (customization.idl: model
// parameters, input bounds) rebuilds the control law between two estimates: the gains for
// the new model, the saturation at the tighter of the configured limits and the new bounds;
// a change that cannot be applied is logged and the previous law stays.
//
// The first command arms the plant (io_bridge holds the vehicle until it): with
// min_ready_planners set, no command goes out until that many planners report ready and
// the owner's trajectory has arrived (arming_gate.hpp).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/services/conversions.hpp"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/services/trajectory_conversions.hpp"
#include "harrier/tracker/altitude_integrator.hpp"
#include "harrier/tracker/arming_gate.hpp"
#include "harrier/tracker/controller.hpp"
#include "harrier/tracker/mode_manager.hpp"
#include "tracker_config.pb.h"

namespace harrier::tracker {
namespace {

namespace topics = services::topics;
using services::NowNs;

int g_min_ready_planners = -1;  // --min-ready-planners; -1: the config's

msg::ControlMode ToMsg(Mode mode) {
  switch (mode) {
    case Mode::kTrajectory:
      return msg::CONTROL_MODE_TRAJECTORY;
    case Mode::kWatchdog:
      return msg::CONTROL_MODE_WATCHDOG;
    case Mode::kHover:
      break;
  }
  return msg::CONTROL_MODE_HOVER;
}

void LogChange(const std::optional<ModeChange>& change) {
  if (change) spdlog::info("mode {} -> {}: {}", ToString(change->from), ToString(change->to), change->why);
}

TrackerConfig TrackerConfigFrom(const config::Tracker& config) {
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

AltitudeIntegratorConfig IntegratorConfigFrom(const config::Tracker& config) {
  AltitudeIntegratorConfig ic;
  if (config.has_altitude_ki_n_per_m_s()) ic.ki_n_per_m_s = config.altitude_ki_n_per_m_s();
  if (config.has_altitude_integral_band_m()) ic.band_m = config.altitude_integral_band_m();
  if (config.has_altitude_integral_max_n()) ic.max_force_n = config.altitude_integral_max_n();
  return ic;
}

// The configured law with a customization's condition: its model, and its input bounds
// within the configured actuator limits. Throws std::invalid_argument when it cannot hover.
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

// The control law in force and what a customization needs to replace it.
class ControlLaw {
 public:
  ControlLaw(const model::DuctedFanParams& params, const TrackerConfig& config)
      : params_(params), config_(config),
        controller_(std::make_unique<TwoDofController>(model::DuctedFan(params), config)) {}

  const TwoDofController& controller() const { return *controller_; }

  // The condition of a new version, applied; or refused with the reason logged, the
  // previous law staying in force.
  void OnCustomization(const msg::Customization& m, ModeManager* modes) {
    if (m.version() == version_) return;
    model::Customization c;
    std::string reason =
        services::FromMsgValidated(m, last_x_hat(model::kX), last_x_hat(model::kZ), &c);
    if (reason.empty() && model::SameCondition(c, in_force_)) {
      // A change of mission or environment only: the law stays (its grid of gains takes
      // about 15 ms to rebuild, three control periods of late commands).
      version_ = c.version;
      in_force_ = c;
      spdlog::info("customization {} in force: condition unchanged, control law kept", c.version);
      return;
    }
    if (reason.empty()) {
      try {
        const auto start = std::chrono::steady_clock::now();
        controller_ = CustomizedController(params_, config_, c);
        const double rebuild_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        modes->SetModel(model::Customized(params_, c));
        version_ = c.version;
        in_force_ = c;
        const TrackerConfig& in_force = controller_->config();
        spdlog::info("customization {} in force: mass {} kg, F_Xb in [{}, {}] N, F_Zb in [{}, {}] N "
                     "(law rebuilt in {:.2f} ms)",
                     c.version, model::Customized(params_, c).mass_kg, in_force.u_min(0),
                     in_force.u_max(0), in_force.u_min(1), in_force.u_max(1), rebuild_ms);
        return;
      } catch (const std::exception& e) {
        reason = e.what();
      }
    }
    spdlog::warn("customization {} refused ({} stays in force): {}", m.version(), version_, reason);
  }

  // The newest estimate (a keep-out region must not contain the vehicle).
  model::StateVector last_x_hat = model::StateVector::Constant(std::nan(""));

 private:
  const model::DuctedFanParams params_;
  const TrackerConfig config_;
  std::unique_ptr<TwoDofController> controller_;
  uint32_t version_ = 0;
  model::Customization in_force_;  // the version the law was built for
};

ModeManagerConfig ModeManagerConfigFrom(const config::Tracker& config) {
  ModeManagerConfig mc;
  if (config.has_trajectory_timeout_s()) mc.trajectory_timeout_s = config.trajectory_timeout_s();
  if (config.has_max_plan_age_s()) mc.max_plan_age_s = config.max_plan_age_s();
  if (config.has_state_timeout_s()) mc.state_timeout_s = config.state_timeout_s();
  if (config.has_hover_max_position_error_m()) {
    mc.hover_max_position_error_m = config.hover_max_position_error_m();
  }
  return mc;
}

// A trajectory sample of the owning planner: converted, checked and handed to the mode
// manager; a refused one is counted and logged (throttled).
// True when the trajectory was taken (valid, not too old).
bool TakeTrajectory(const msg::Trajectory& t, const services::ReceivedInfo& info,
                    ModeManager* modes, uint64_t* refused, services::LogThrottle* log) {
  TrajectorySample sample;
  std::string error;
  if (!services::FromMsg(t, &sample.spline, &error)) {
    ++*refused;
    if (log->Allow(info.receive_ns)) {
      spdlog::warn("refused trajectory {} from '{}': {} ({} refused in all)", t.header().seq(),
                   t.header().source(), error, *refused);
    }
    return false;
  }
  sample.t_start_ns = t.t_start_ns();
  sample.received_ns = info.receive_ns;
  sample.source = t.header().source().to_string();
  sample.seq = t.header().seq();
  sample.forward_flight = t.kind() == msg::TRAJECTORY_KIND_FORWARD_FLIGHT;
  sample.stands_for_s = std::isfinite(t.stands_for_s()) ? std::clamp(t.stands_for_s(), 0.0, 10.0) : 0.0;
  const std::string source = sample.source;
  const TrajectoryUpdate update = modes->OnTrajectory(std::move(sample));
  if (update.refused) {
    ++*refused;
    if (log->Allow(info.receive_ns)) {
      spdlog::warn("refused trajectory {} from '{}': its plan started {:.0f} ms before it "
                   "arrived (max_plan_age_s) ({} refused in all)",
                   t.header().seq(), source, update.plan_age_ms, *refused);
    }
    return false;
  }
  if (update.owner_changed) {
    spdlog::warn("trajectory owner {} -> {}: {:.1f} ms since the last sample of {}",
                 update.previous_source, source, update.since_previous_ms, update.previous_source);
  } else if (update.first) {
    spdlog::info("first trajectory, from {}", source);
  }
  return true;
}

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::Tracker>(node.config_path);
  const model::DuctedFan fan(config::FromConfig(config.fan()));
  ControlLaw law(fan.params(), TrackerConfigFrom(config));  // throws on a bad config
  ModeManager modes(fan.params(), ModeManagerConfigFrom(config));       // or a failed CARE
  if (config.has_target_x_m() || config.has_target_z_m()) {
    modes.SetHoverTarget(config.target_x_m(), config.target_z_m());
  }
  ArmingGateConfig arming_config;
  arming_config.min_ready_planners = g_min_ready_planners >= 0
                                         ? g_min_ready_planners
                                         : static_cast<int>(config.min_ready_planners());
  ArmingGate arming(arming_config);
  services::LogThrottle arming_log(5.0);
  AltitudeIntegrator integral(IntegratorConfigFrom(config));  // throws on a bad config
  // A release carries the hover input only for whoever plots it: io_bridge ignores it.
  const model::InputVector release_input = fan.HoverInput();
  const uint32_t vehicle_id = config.vehicle_id();
  spdlog::info("hover LQR gain K =\n{}", [&] {
    std::ostringstream s;
    s << law.controller().hover_gain();
    return s.str();
  }());
  if (const GainGrid& grid = law.controller().forward_flight_gains(); !grid.gains.empty()) {
    spdlog::info("forward flight gains: {} x {} points over theta [{:.2f}, {:.2f}] rad, x' [{}, {}] "
                 "m/s, every closed loop stable (worst Re {:.4f} 1/s)",
                 grid.theta_points, grid.velocity_points, grid.theta_min, grid.theta_max,
                 grid.velocity_min, grid.velocity_max, grid.worst_closed_loop_real);
  }

  services::Participant participant(services::MakeParticipantOptions(node));
  services::Writer<msg::CommandPubSubType> command_writer(participant, topics::kCommand,
                                                          topics::kCommandWriter);
  std::mutex mutex;  // guards everything below, shared by the listener and watchdog threads
  msg::Command command;
  uint64_t computed = 0;
  int64_t last_sample_ns = 0;  // of the last estimate, for the integral's step
  // The measurement stamp of the last estimate commanded from: a release carries it, so
  // io_bridge knows it supersedes that command and no later one.
  int64_t last_measurement_stamp_ns = 0;
  uint64_t trajectories_refused = 0;
  services::LogThrottle refuse_log(1.0);
  bool announced_armed = false;

  services::ReaderCallbacks<msg::Mission> mission_callbacks;
  mission_callbacks.on_sample = [&](const msg::Mission& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != vehicle_id) return;
    if (!std::isfinite(m.target_x_m()) || !std::isfinite(m.target_z_m())) {
      spdlog::warn("refused mission {}: non-finite target", m.mission_id());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex);
    modes.SetHoverTarget(m.target_x_m(), m.target_z_m());
    spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", m.mission_id(), m.target_x_m(),
                 m.target_z_m());
  };
  services::ReaderCallbacks<msg::StateEstimate> state_callbacks;
  state_callbacks.on_sample = [&](const msg::StateEstimate& s, const services::ReceivedInfo& info) {
    if (!s.valid()) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (!arming.Armed(info.receive_ns)) return;  // the watchdog loop says why
    if (!announced_armed) {
      announced_armed = true;
      if (arming_config.min_ready_planners > 0) {
        const std::vector<std::string> ready = arming.Ready(info.receive_ns);
        std::string names;
        for (const std::string& n : ready) names += (names.empty() ? "" : ", ") + n;
        spdlog::info("commanding the plant: {} ready", names);
      }
    }
    const model::StateVector x_hat = services::FromMsg(s);
    const ReferenceChoice choice = modes.OnState(info.receive_ns, NowNs(), law.controller(), &x_hat);
    LogChange(choice.change);
    if (choice.change) integral.Reset();
    law.last_x_hat = x_hat;
    const model::InputVector u = law.controller().Compute(
        x_hat, choice.reference, integral.FxbCorrection(x_hat(model::kTheta)));
    const double dt_s =
        last_sample_ns == 0 ? 0.0 : 1e-9 * static_cast<double>(s.sample_time_ns() - last_sample_ns);
    last_sample_ns = s.sample_time_ns();
    const TrackerConfig& limits = law.controller().config();
    // Toward the hover target, or in forward flight the plan's altitude.
    const double z_command =
        choice.reference.forward_flight ? choice.reference.x_d(model::kZ) : modes.target_z_m();
    integral.Update(x_hat(model::kZ), z_command, dt_s, u, limits.u_min, limits.u_max);
    services::ToMsg(u, &command);
    command.mode(ToMsg(modes.mode()));
    command.state_stamp_ns(s.header().stamp_ns());
    command.state_seq(s.header().seq());
    command.measurement_stamp_ns(s.measurement_stamp_ns());
    last_measurement_stamp_ns = s.measurement_stamp_ns();
    command.trajectory_source(choice.trajectory_source);
    command.trajectory_seq(choice.trajectory_seq);
    std::copy(choice.reference.x_d.data(), choice.reference.x_d.data() + model::kStateDim,
              command.reference_state().begin());
    std::copy(choice.reference.u_d.data(), choice.reference.u_d.data() + model::kInputDim,
              command.reference_input().begin());
    command_writer.Publish(command);
    ++computed;
  };
  services::ReaderCallbacks<msg::Customization> customization_callbacks;
  customization_callbacks.on_sample = [&](const msg::Customization& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    law.OnCustomization(m, &modes);
  };
  services::ReaderCallbacks<msg::Trajectory> trajectory_callbacks;
  trajectory_callbacks.on_sample = [&](const msg::Trajectory& t,
                                       const services::ReceivedInfo& info) {
    if (t.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (TakeTrajectory(t, info, &modes, &trajectories_refused, &refuse_log)) arming.OnTrajectory();
  };
  services::ReaderCallbacks<msg::PlannerStatus> status_callbacks;
  status_callbacks.on_sample = [&](const msg::PlannerStatus& p, const services::ReceivedInfo& info) {
    if (p.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    arming.OnPlannerStatus(p.planner_id().to_string(), p.ready(), info.receive_ns);
  };
  services::Reader<msg::TrajectoryPubSubType> trajectory_reader(
      participant, topics::kTrajectory, topics::kTrajectoryReader, trajectory_callbacks);
  services::Reader<msg::MissionPubSubType> mission_reader(
      participant, topics::kMission, topics::kMissionReader, mission_callbacks);
  services::Reader<msg::CustomizationPubSubType> customization_reader(
      participant, topics::kCustomization, topics::kCustomizationReader, customization_callbacks);
  std::optional<services::Reader<msg::PlannerStatusPubSubType>> status_reader;
  if (arming_config.min_ready_planners > 0) {
    status_reader.emplace(participant, topics::kPlannerStatus, topics::kPlannerStatusReader,
                          status_callbacks);
  }
  services::Reader<msg::StateEstimatePubSubType> state_reader(
      participant, topics::kState, topics::kStateReader, state_callbacks);

  // Watchdog at the command rate: estimates stopped -> releases, said once.
  uint64_t watchdog_commands = 0;
  const int64_t start_ns = NowNs();
  while (!services::WaitForShutdown(std::chrono::milliseconds(5))) {
    const int64_t now_ns = NowNs();
    std::lock_guard<std::mutex> lock(mutex);
    std::optional<ModeChange> change;
    if (!arming.Armed(now_ns)) {
      // Said from here, not from the estimates, so that it is said without them too.
      if (arming_log.Allow(now_ns)) {
        const double up_s = 1e-9 * static_cast<double>(now_ns - start_ns);
        // Planners take a few seconds to warm up; past that, waiting is worth a warning.
        spdlog::log(up_s > 10.0 ? spdlog::level::warn : spdlog::level::info,
                    "not commanding the plant yet ({:.0f} s up): {}", up_s,
                    arming.WaitingFor(now_ns));
      }
      continue;
    }
    if (!modes.OnWatchdogTick(now_ns, &change)) continue;
    LogChange(change);
    if (change) integral.Reset();
    services::ToMsg(release_input, &command);
    command.mode(ToMsg(modes.mode()));
    command.state_stamp_ns(0);
    command.state_seq(0);
    command.measurement_stamp_ns(last_measurement_stamp_ns);
    command.reference_state().fill(std::nan(""));
    command.reference_input().fill(std::nan(""));
    command_writer.Publish(command);
    ++watchdog_commands;
  }
  std::lock_guard<std::mutex> lock(mutex);
  spdlog::info("stopping: {} commands from estimates, {} releases (watchdog), {} trajectories "
               "refused, {} owner changes; altitude integral {:.3f} N ({} steps held at the "
               "thrust limit)",
               computed, watchdog_commands, trajectories_refused, modes.owner_changes(),
               integral.force_n(), integral.held_at_limit());
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::tracker

int main(int argc, char** argv) {
  return harrier::services::RunNode(
      "tracker", argc, argv, /*config_required=*/true,
      [](CLI::App& app) {
        app.add_option("--min-ready-planners", harrier::tracker::g_min_ready_planners,
                       "planners that must report ready before the first command, whatever "
                       "the config's min_ready_planners says (a flight with fewer planners)")
            ->check(CLI::Range(0, 16));
      },
      harrier::tracker::Run);
}
