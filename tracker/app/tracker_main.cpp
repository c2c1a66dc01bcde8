// tracker: the 2-DOF control law (paper Fig. 1) as a DDS node. The policy is
// tracker::Tracker (tracker.hpp); this file converts samples, publishes what it returns and
// logs. It runs once per state estimate, on the DDS listener thread, and publishes the
// command at once; a 5 ms watchdog loop publishes releases while estimates are missing.
#include <spdlog/spdlog.h>

#include <chrono>
#include <mutex>
#include <optional>

#include "harrier/config/config.hpp"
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
#include "tracker_io.hpp"

namespace harrier::tracker {
namespace {

namespace topics = services::topics;
using services::NowNs;

int Run(const services::NodeOptions& node) {
  const auto file = config::LoadConfigOrThrow<config::Tracker>(node.config_path, node.config_overrides);
  Tracker tracker(TrackerNodeConfigFrom(file));  // throws on a bad config
  const uint32_t vehicle_id = file.vehicle_id();
  LogLaw(tracker.controller());

  services::Participant participant(services::MakeParticipantOptions(node));
  services::Writer<msg::CommandPubSubType> command_writer(participant, topics::kCommand,
                                                          topics::kCommandWriter);
  std::mutex mutex;  // guards the tracker and the message, shared by the listener and watchdog
  msg::Command command;
  services::LogThrottle refuse_log(1.0), arming_log(5.0);
  const auto publish = [&](const PlantCommand& c, const msg::StateEstimate* s) {
    if (c.change) Log(*c.change);
    ToMsg(c, &command);
    command.state_stamp_ns(s ? s->header().stamp_ns() : 0);
    command.state_seq(s ? s->header().seq() : 0);
    command.customization_version(tracker.customization().version);
    command_writer.Publish(command);
  };
  services::ReaderCallbacks<msg::Mission> missions;
  missions.on_sample = [&](const msg::Mission& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (const std::string bad = tracker.SetHoverTarget(m.target_x_m(), m.target_z_m()); !bad.empty()) {
      spdlog::warn("refused mission {}: {}", m.mission_id(), bad);
      return;
    }
    spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", m.mission_id(), m.target_x_m(),
                 m.target_z_m());
  };
  services::ReaderCallbacks<msg::StateEstimate> states;
  states.on_sample = [&](const msg::StateEstimate& s, const services::ReceivedInfo& info) {
    if (!s.valid()) return;
    std::lock_guard<std::mutex> lock(mutex);
    const EstimateSample e{services::FromMsg(s), s.sample_time_ns(), s.measurement_stamp_ns()};
    const std::optional<PlantCommand> c = tracker.OnEstimate(e, info.receive_ns, NowNs());
    if (!c) return;  // not armed: the watchdog loop says why
    if (c->first) LogArmed(tracker, info.receive_ns);
    publish(*c, &s);
  };
  services::ReaderCallbacks<msg::Customization> customizations;
  customizations.on_sample = [&](const msg::Customization& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    model::Customization c;
    std::string error;
    if (!services::FromMsg(m, &c, &error)) c.version = m.version();
    if (const auto outcome = tracker.OnCustomizationReceived(c, error, NowNs(), m.header().source().to_string())) {
      Log(*outcome, tracker);
    }
  };
  services::ReaderCallbacks<msg::Trajectory> trajectories;
  trajectories.on_sample = [&](const msg::Trajectory& t, const services::ReceivedInfo& info) {
    if (t.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    TrajectorySample sample;
    std::string error;
    if (!FromMsg(t, info.receive_ns, &sample, &error)) {
      tracker.OnTrajectoryRefused();
      if (refuse_log.Allow(info.receive_ns)) LogRefused(t, error, tracker.stats().trajectories_refused);
      return;
    }
    const TrajectoryUpdate u = tracker.OnTrajectory(std::move(sample));
    Log(u, t, tracker.stats().trajectories_refused, !u.refused || refuse_log.Allow(info.receive_ns));
  };
  services::ReaderCallbacks<msg::PlannerStatus> statuses;
  statuses.on_sample = [&](const msg::PlannerStatus& p, const services::ReceivedInfo& info) {
    if (p.vehicle_id() != vehicle_id) return;
    std::lock_guard<std::mutex> lock(mutex);
    const model::PlannerReport report{p.planner_id().to_string(), p.ownership_strength(), p.publishing(),
                                      p.customization_version(), info.receive_ns};
    if (const auto outcome = tracker.OnPlannerStatus(report, p.ready())) Log(*outcome, tracker);
  };
  services::Reader<msg::TrajectoryPubSubType> trajectory_reader(
      participant, topics::kTrajectory, topics::kTrajectoryReader, trajectories);
  services::Reader<msg::MissionPubSubType> mission_reader(participant, topics::kMission,
                                                         topics::kMissionReader, missions);
  // Following the planners, the versions they have in force (with their content); alone,
  // the operator's.
  const bool follow = tracker.config().customization_from_planners;
  services::Reader<msg::CustomizationPubSubType> customization_reader(
      participant, follow ? topics::kCustomizationInForce : topics::kCustomization,
      follow ? topics::kCustomizationInForceReader : topics::kCustomizationReader, customizations);
  std::optional<services::Reader<msg::PlannerStatusPubSubType>> status_reader;
  if (tracker.config().arming.min_ready_planners > 0 || tracker.config().customization_from_planners) {
    status_reader.emplace(participant, topics::kPlannerStatus, topics::kPlannerStatusReader, statuses);
  }
  services::Reader<msg::StateEstimatePubSubType> state_reader(participant, topics::kState,
                                                              topics::kStateReader, states);

  const int64_t start_ns = NowNs();
  while (!services::WaitForShutdown(std::chrono::milliseconds(5))) {
    const int64_t now_ns = NowNs();
    std::lock_guard<std::mutex> lock(mutex);
    if (!tracker.Armed(now_ns)) {
      // Said from here, not from the estimates, so that it is said without them too.
      if (arming_log.Allow(now_ns)) {
        const double up_s = 1e-9 * static_cast<double>(now_ns - start_ns);
        // Planners take a few seconds to warm up; past that, waiting is worth a warning.
        spdlog::log(up_s > 10.0 ? spdlog::level::warn : spdlog::level::info,
                    "not commanding the plant yet ({:.0f} s up): {}", up_s, tracker.WaitingFor(now_ns));
      }
      continue;
    }
    if (const std::optional<PlantCommand> release = tracker.OnWatchdogTick(now_ns)) publish(*release, nullptr);
  }
  std::lock_guard<std::mutex> lock(mutex);
  Log(tracker.stats());
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::tracker

int main(int argc, char** argv) {
  return harrier::services::RunNode(
      "tracker", argc, argv, /*config_required=*/true, nullptr, harrier::tracker::Run);
}
