// tracker: the 2-DOF control law (paper Fig. 1). Runs once per state estimate, on the DDS
// listener thread, and publishes the command at once; until a planner publishes (issue 4)
// the reference is hover at the mission target, which stays the fallback mode for good.
// A watchdog publishes the safe command (mode WATCHDOG) while estimates are missing.
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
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

const char* ModeName(msg::ControlMode mode) {
  switch (mode) {
    case msg::CONTROL_MODE_HOVER:
      return "hover";
    case msg::CONTROL_MODE_TRAJECTORY:
      return "trajectory";
    case msg::CONTROL_MODE_WATCHDOG:
      return "watchdog";
  }
  return "?";
}

int Run(const services::NodeOptions& node) {
  const auto config = services::LoadConfigOrThrow<config::Tracker>(node.config_path);
  const model::DuctedFan fan(services::FromConfig(config.fan()));
  TrackerConfig tc;
  tc.q_diag = services::VectorOr<6>(config.q_diag(), tc.q_diag);
  tc.r_diag = services::VectorOr<2>(config.r_diag(), tc.r_diag);
  tc.u_min = services::VectorOr<2>(config.u_min_n(), tc.u_min);
  tc.u_max = services::VectorOr<2>(config.u_max_n(), tc.u_max);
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

  auto set_mode = [&](msg::ControlMode next, const char* why) {
    if (next == mode && announced) return;
    spdlog::info("mode {} -> {}: {}", ModeName(mode), ModeName(next), why);
    mode = next;
    announced = true;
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
    set_mode(msg::CONTROL_MODE_HOVER, "state estimates available");
    const Reference ref = controller.HoverReference(target_x, target_z);
    const model::InputVector u = controller.Compute(services::FromMsg(s), ref);
    services::ToMsg(u, &command);
    command.mode(mode);
    command.state_stamp_ns(s.header().stamp_ns());
    command.state_seq(s.header().seq());
    command.measurement_stamp_ns(s.measurement_stamp_ns());
    command.trajectory_source("");
    command.trajectory_seq(0);
    command_writer.Publish(command);
    ++computed;
  };
  services::Reader<msg::MissionPubSubType> mission_reader(
      participant, topics::kMission, topics::kMissionReader, mission_callbacks);
  services::Reader<msg::StateEstimatePubSubType> state_reader(
      participant, topics::kState, topics::kStateReader, state_callbacks);

  // Watchdog at the command rate: estimates stopped -> the safe command, said once.
  const int64_t timeout_ns = static_cast<int64_t>(state_timeout_s * 1e9);
  uint64_t watchdog_commands = 0;
  while (!services::WaitForShutdown(std::chrono::milliseconds(5))) {
    std::lock_guard<std::mutex> lock(mutex);
    if (last_state_rx_ns == 0 || NowNs() - last_state_rx_ns <= timeout_ns) continue;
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
  spdlog::info("stopping: {} commands from estimates, {} watchdog commands", computed,
               watchdog_commands);
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::tracker

int main(int argc, char** argv) {
  return harrier::services::RunNode("tracker", argc, argv, /*config_required=*/true, nullptr,
                                    harrier::tracker::Run);
}
