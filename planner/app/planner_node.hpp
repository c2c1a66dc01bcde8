#pragma once
// The planner process's DDS node: its inputs (estimates, mission, customizations) into an
// inbox, planner::PlannerCore's steps out as trajectories and status, the keep-alive
// thread, and the rejoin on silence or a freeze (planner_main.cpp says what each does).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/planner/planner_core.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/runtime.hpp"
#include "harrier/services/topics.hpp"
#include "planner_settings.hpp"

namespace harrier::planner {

// What the listener threads hand to the solve loop.
struct Inbox {
  std::mutex mutex;
  std::condition_variable new_state;  // notified on every accepted estimate
  std::optional<model::StateVector> state;
  int64_t state_time_ns = 0;
  int64_t received_ns = 0;  // local clock; 0: no estimate yet
  uint64_t estimates = 0;   // accepted since start
  MissionInput mission;
  uint32_t mission_id = 0;           // of `mission`
  uint32_t refused_mission_id = 0;   // newest refused, with its reason
  std::string refused_mission_reason;
  std::optional<model::Customization> customization;  // newest received, not yet taken
  uint32_t in_force_version = 0;                      // the core's, as of the last loop
  std::optional<model::Customization> in_force;       // and its content
  uint32_t malformed_version = 0;                     // newest that did not convert
  std::string malformed_reason;
};

// The plan last published, shared with the keep-alive thread.
struct SharedPlan {
  explicit SharedPlan(double keepalive_period_s) : keepalive(keepalive_period_s) {}
  std::mutex mutex;  // also serialises trajectory_writer.Publish()
  msg::Trajectory plan;
  KeepAlive keepalive;
};

enum class LoopEnd { kShutdown, kRejoin };

// What a planner knew when it left the domain, for the node that joins it again: the
// mission and the customization in force, so that it flies them from its first plan
// rather than holding where the vehicle is until the console's samples arrive again.
struct Carried {
  MissionInput mission;
  std::optional<model::Customization> customization;
};

// The DDS side of the planner: inputs into the inbox, the core's steps out as trajectories
// and status, and the keep-alive thread.
class PlannerNode {
 public:
  // rejoining: silence counts from now, so a node that never hears an estimate (the link
  // is still down) joins again too.
  // inject_failure: SIGUSR1/SIGUSR2's flag, every solve failing while set.
  PlannerNode(const services::NodeOptions& node, const NodeSettings& settings, bool rejoining,
              const Carried& carried, const std::atomic<bool>& inject_failure)
      : settings_(settings),
        inject_failure_(inject_failure),
        core_(settings.core, services::NowNs(), services::NowNs),  // throws on a bad config
        participant_(services::MakeParticipantOptions(node)),
        trajectory_writer_(participant_, services::topics::kTrajectory, services::topics::kTrajectoryWriter,
                           [&](services::fdds::DataWriterQos& qos) {
                             qos.ownership_strength().value = settings.ownership_strength;
                           }),
        status_writer_(participant_, services::topics::kPlannerStatus, services::topics::kPlannerStatusWriter),
        mission_reader_(participant_, services::topics::kMission, services::topics::kMissionReader, MissionCallbacks()),
        customization_reader_(participant_, services::topics::kCustomization, services::topics::kCustomizationReader,
                              CustomizationCallbacks(/*in_force=*/false)),
        in_force_writer_(participant_, services::topics::kCustomizationInForce,
                         services::topics::kCustomizationInForceWriter),
        in_force_reader_(participant_, services::topics::kCustomizationInForce,
                         services::topics::kCustomizationInForceReader, CustomizationCallbacks(/*in_force=*/true)),
        state_reader_(participant_, services::topics::kState, services::topics::kStateReader, StateCallbacks()),
        shared_(settings.keepalive_period_s) {
    out_.vehicle_id(settings.vehicle_id);
    out_.planner_id(node.name);
    status_.planner_id(node.name);
    status_.ownership_strength(settings.ownership_strength);
    status_.vehicle_id(settings.vehicle_id);
    if (rejoining) {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      if (inbox_.received_ns == 0) inbox_.received_ns = services::NowNs();
      if (!inbox_.mission.has_mission && carried.mission.has_mission) inbox_.mission = carried.mission;
      if (!inbox_.customization && carried.customization) inbox_.customization = carried.customization;
    }
    keepalive_thread_ = std::thread([this] { KeepAliveLoop(); });
  }
  ~PlannerNode() {
    stop_.store(true);
    if (keepalive_thread_.joinable()) keepalive_thread_.join();
  }

  LoopEnd Loop();
  /// The node's totals, as its last log line.
  void LogSummary();
  /// The mission and customization in force, for a node that joins the domain again.
  Carried Carry() {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    return Carried{inbox_.mission, core_.in_force()};
  }

 private:
  services::ReaderCallbacks<msg::StateEstimate> StateCallbacks();
  services::ReaderCallbacks<msg::Mission> MissionCallbacks();
  // in_force: the versions planners have in force (this one's after a restart, the other's):
  // taken only when newer than anything received or in force here.
  services::ReaderCallbacks<msg::Customization> CustomizationCallbacks(bool in_force);
  void ApplyCustomization(const std::optional<Estimate>& estimate);
  void RefuseCustomization(uint32_t version, const std::string& reason);
  void KeepAliveLoop();
  void AnswerMission(const Inbox& inbox);  // under inbox.mutex
  void PublishStatusIfDue(int64_t now_ns);
  void Handle(const CoreStep& step, int64_t now_ns);
  // Until an estimate newer than t0_ns arrives, or 20 ms pass (shutdown, silence and the
  // status keep being checked by the loop).
  void WaitForEstimateAfter(int64_t t0_ns) {
    std::unique_lock<std::mutex> lock(inbox_.mutex);
    inbox_.new_state.wait_for(lock, std::chrono::milliseconds(20),
                              [&] { return inbox_.state_time_ns > t0_ns || services::ShutdownRequested(); });
  }
  void StopKeepAlive() {
    std::lock_guard<std::mutex> lock(shared_.mutex);
    shared_.keepalive.Stop();
  }
  // The loop's own time in an iteration, beyond its solve (publishing, customization,
  // status): what a blocked DDS call or a stall would show in.
  void NoteOverhead(std::chrono::steady_clock::time_point loop_start, double solve_time_s) {
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - loop_start).count();
    overhead_ms_.Add(std::max(0.0, ms - 1e3 * solve_time_s));
  }

  const NodeSettings settings_;
  const std::atomic<bool>& inject_failure_;
  PlannerCore core_;
  services::LogThrottle hover_blocked_log_{2.0};
  services::Participant participant_;
  services::Writer<msg::TrajectoryPubSubType> trajectory_writer_;
  services::Writer<msg::PlannerStatusPubSubType> status_writer_;
  Inbox inbox_;  // before the readers, whose callbacks fill it
  services::Reader<msg::MissionPubSubType> mission_reader_;
  services::Reader<msg::CustomizationPubSubType> customization_reader_;
  services::Writer<msg::CustomizationPubSubType> in_force_writer_;
  services::Reader<msg::CustomizationPubSubType> in_force_reader_;
  services::Reader<msg::StateEstimatePubSubType> state_reader_;
  msg::Trajectory out_;
  SharedPlan shared_;
  msg::PlannerStatus status_;
  int64_t next_status_ns_ = 0;
  services::LogThrottle fail_log_{1.0};
  // The newest 2^16 of each (11 min at 100 Hz, 512 kB; the maximum covers all): a whole
  // flight's would grow 8 bytes a solve.
  services::SampleStats solve_ms_{1 << 16};
  services::SampleStats prepare_ms_{1 << 16};  // real-time iterations' preparations
  services::SampleStats overhead_ms_{1 << 16};  // NoteOverhead
  std::atomic<bool> stop_{false};
  std::atomic<double> frozen_s_{0.0};  // > 0: the keep-alive thread saw the process frozen this long
  std::thread keepalive_thread_;
};

}  // namespace harrier::planner
