// tracker: the 2-DOF control law (paper Fig. 1). Runs once per state estimate, on the DDS
// listener thread, and publishes the command at once. The reference is the owning
// planner's trajectory evaluated at wall-clock time (paper Fig. 7: the part consumed by
// computation is skipped), with the gain schedule K(theta_d) and the inner theta PD loop;
// hover LQR at the mission target when there is no trajectory, or it is stale or past
// its horizon. A watchdog publishes the safe command (mode WATCHDOG) while estimates are
// missing.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <optional>
#include <thread>

#include <spdlog/spdlog.h>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/planner/hover_mpc.hpp"
#include "harrier/services/trajectory_conversions.hpp"
#include "harrier/services/config.hpp"
#include "harrier/services/conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/tracker/controller.hpp"
#include "tracker_config.pb.h"

namespace harrier::tracker {
namespace {

namespace topics = services::topics;
using services::NowNs;

int Run(const services::NodeOptions& node) {
  const auto config = services::LoadConfigOrThrow<config::Tracker>(node.config_path);
  const model::DuctedFan fan(services::FromConfig(config.fan()));
  TrackerConfig tc;
  tc.q_diag = services::VectorOr<6>(config.q_diag(), tc.q_diag);
  tc.r_diag = services::VectorOr<2>(config.r_diag(), tc.r_diag);
  tc.u_min = services::VectorOr<2>(config.u_min_n(), tc.u_min);
  tc.u_max = services::VectorOr<2>(config.u_max_n(), tc.u_max);
  if (config.has_gain_schedule_span_rad()) tc.gain_schedule_span_rad = config.gain_schedule_span_rad();
  if (config.has_gain_schedule_points()) {
    tc.gain_schedule_points = static_cast<int>(config.gain_schedule_points());
  }
  if (config.has_theta_kp_n_per_rad()) tc.theta_kp_n_per_rad = config.theta_kp_n_per_rad();
  if (config.has_theta_kd_n_s_per_rad()) tc.theta_kd_n_s_per_rad = config.theta_kd_n_s_per_rad();
  const int64_t trajectory_timeout_ns = static_cast<int64_t>(
      (config.has_trajectory_timeout_s() ? config.trajectory_timeout_s() : 0.25) * 1e9);
  const TwoDofController controller(fan, tc);  // throws on a bad config or a failed CARE
  const double state_timeout_s = config.has_state_timeout_s() ? config.state_timeout_s() : 0.05;
  const model::InputVector safe_command =
      services::VectorOr<2>(config.safe_command_n(), fan.HoverInput());
  const uint32_t vehicle_id = config.vehicle_id();
  spdlog::info("hover LQR gain K =\n{}", [&] {
    std::ostringstream s;
    s << controller.hover_gain();
    return s.str();
  }());

  services::Participant participant(services::MakeParticipantOptions(node));
  services::Writer<msg::CommandPubSubType> command_writer(participant, topics::kCommand,
                                                          topics::kCommandWriter);
  std::mutex mutex;  // guards everything below, shared by the listener and watchdog threads
  double target_x = config.target_x_m();
  double target_z = config.target_z_m();
  int64_t last_state_rx_ns = 0;
  msg::ControlMode mode = msg::CONTROL_MODE_HOVER;
  bool announced = false;
  msg::Command command;
  uint64_t computed = 0;
  // The trajectory in use: the newest valid sample of the owning writer.
  struct ActiveTrajectory {
    planner::SplineTrajectory spline;
    int64_t t_start_ns = 0;
    int64_t received_ns = 0;
    std::string source;
    uint64_t seq = 0;
  };
  std::optional<ActiveTrajectory> trajectory;
  uint64_t trajectories_refused = 0;
  uint64_t owner_changes = 0;
  services::LogThrottle refuse_log(1.0);
  const char* hover_reason = "no trajectory yet";

  auto set_mode = [&](msg::ControlMode next, const char* why) {
    if (next == mode && announced) return;
    spdlog::info("mode {} -> {}: {}", services::ToString(mode), services::ToString(next), why);
    mode = next;
    announced = true;
  };

  // Reference at wall-clock time now_ns; nullopt -> hover (hover_reason says why).
  auto trajectory_reference = [&](int64_t now_ns) -> std::optional<Reference> {
    if (!trajectory) {
      hover_reason = "no trajectory";
      return std::nullopt;
    }
    if (now_ns - trajectory->received_ns > trajectory_timeout_ns) {
      hover_reason = "trajectory stale (no new sample within trajectory_timeout_s)";
      return std::nullopt;
    }
    // Clocks of other hosts may run slightly ahead: never evaluate before the start.
    const double tau = std::max(0.0, 1e-9 * static_cast<double>(now_ns - trajectory->t_start_ns));
    if (tau > trajectory->spline.horizon_s) {
      hover_reason = "trajectory past its horizon";
      return std::nullopt;
    }
    const planner::DesiredPoint d =
        planner::EvaluateDuctedFanTrajectory(fan.params(), trajectory->spline, tau);
    if (!d.state.allFinite() || !d.input.allFinite()) {
      hover_reason = "trajectory evaluates to non-finite values";
      return std::nullopt;
    }
    return Reference{d.state, d.input, /*inner_loop=*/true};
  };

  services::ReaderCallbacks<msg::Mission> mission_callbacks;
  mission_callbacks.on_sample = [&](const msg::Mission& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != vehicle_id) return;
    if (!std::isfinite(m.target_x_m()) || !std::isfinite(m.target_z_m())) {
      spdlog::warn("refused mission {}: non-finite target", m.mission_id());
      return;
    }
    std::lock_guard<std::mutex> lock(mutex);
    target_x = m.target_x_m();
    target_z = m.target_z_m();
    spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", m.mission_id(), target_x, target_z);
  };
  services::ReaderCallbacks<msg::StateEstimate> state_callbacks;
  state_callbacks.on_sample = [&](const msg::StateEstimate& s, const services::ReceivedInfo& info) {
    if (!s.valid()) return;
    std::lock_guard<std::mutex> lock(mutex);
    last_state_rx_ns = info.receive_ns;
    const std::optional<Reference> traj_ref = trajectory_reference(NowNs());
    if (traj_ref) {
      set_mode(msg::CONTROL_MODE_TRAJECTORY, "tracking the planner's trajectory");
    } else {
      set_mode(msg::CONTROL_MODE_HOVER, hover_reason);
    }
    const Reference ref = traj_ref ? *traj_ref : controller.HoverReference(target_x, target_z);
    const model::InputVector u = controller.Compute(services::FromMsg(s), ref);
    services::ToMsg(u, &command);
    command.mode(mode);
    command.state_stamp_ns(s.header().stamp_ns());
    command.state_seq(s.header().seq());
    command.measurement_stamp_ns(s.measurement_stamp_ns());
    command.trajectory_source(traj_ref ? trajectory->source : "");
    command.trajectory_seq(traj_ref ? trajectory->seq : 0);
    command_writer.Publish(command);
    ++computed;
  };
  services::ReaderCallbacks<msg::Trajectory> trajectory_callbacks;
  trajectory_callbacks.on_sample = [&](const msg::Trajectory& t,
                                       const services::ReceivedInfo& info) {
    if (t.vehicle_id() != vehicle_id) return;
    planner::SplineTrajectory spline;
    std::string error;
    std::lock_guard<std::mutex> lock(mutex);
    if (!services::FromMsg(t, &spline, &error)) {
      ++trajectories_refused;
      if (refuse_log.Allow(info.receive_ns)) {
        spdlog::warn("refused trajectory {} from '{}': {} ({} refused in all)", t.header().seq(),
                     t.header().source(), error, trajectories_refused);
      }
      return;
    }
    const std::string source = t.header().source().to_string();
    if (trajectory && trajectory->source != source) {
      ++owner_changes;
      spdlog::warn("trajectory owner {} -> {}: {:.1f} ms since the last sample of {}",
                   trajectory->source, source,
                   1e-6 * static_cast<double>(info.receive_ns - trajectory->received_ns),
                   trajectory->source);
    } else if (!trajectory) {
      spdlog::info("first trajectory, from {}", source);
    }
    trajectory = ActiveTrajectory{std::move(spline), t.t_start_ns(), info.receive_ns,
                                  source, t.header().seq()};
  };
  services::Reader<msg::TrajectoryPubSubType> trajectory_reader(
      participant, topics::kTrajectory, topics::kTrajectoryReader, trajectory_callbacks);
  services::Reader<msg::MissionPubSubType> mission_reader(
      participant, topics::kMission, topics::kMissionReader, mission_callbacks);
  services::Reader<msg::StateEstimatePubSubType> state_reader(
      participant, topics::kState, topics::kStateReader, state_callbacks);

  // Watchdog at the command rate: estimates stopped -> the safe command, said once.
  const int64_t timeout_ns = static_cast<int64_t>(state_timeout_s * 1e9);
  uint64_t watchdog_commands = 0;
  // A late wake-up of this loop (the process or the machine stalled) delays the estimates'
  // arrival as much; it is added to the timeout so that only the estimator's silence trips
  // the watchdog.
  // The credit lasts one timeout after the stall: the estimator needs a round to catch up.
  int64_t last_wake_ns = NowNs();
  int64_t stall_ns = 0;
  int64_t stall_end_ns = 0;
  while (!services::WaitForShutdown(std::chrono::milliseconds(5))) {
    const int64_t now_ns = NowNs();
    const int64_t lateness_ns = std::max<int64_t>(0, now_ns - last_wake_ns - 10'000'000);
    last_wake_ns = now_ns;
    if (lateness_ns > 0) {
      stall_ns = lateness_ns;
      stall_end_ns = now_ns;
    }
    const int64_t slack_ns = now_ns - stall_end_ns <= timeout_ns ? stall_ns : 0;
    std::lock_guard<std::mutex> lock(mutex);
    if (last_state_rx_ns == 0 || now_ns - last_state_rx_ns <= timeout_ns + slack_ns) continue;
    set_mode(msg::CONTROL_MODE_WATCHDOG, "no state estimate within the state timeout");
    services::ToMsg(safe_command, &command);
    command.mode(mode);
    command.state_stamp_ns(0);
    command.state_seq(0);
    command.measurement_stamp_ns(0);
    command_writer.Publish(command);
    ++watchdog_commands;
  }
  std::lock_guard<std::mutex> lock(mutex);
  spdlog::info("stopping: {} commands from estimates, {} watchdog commands, {} trajectories "
               "refused, {} owner changes",
               computed, watchdog_commands, trajectories_refused, owner_changes);
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::tracker

int main(int argc, char** argv) {
  return harrier::services::RunNode("tracker", argc, argv, /*config_required=*/true, nullptr,
                                    harrier::tracker::Run);
}
