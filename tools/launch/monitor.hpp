#pragma once
// Passive observer of a running stack, shared by harrier_launch and harrier_latency:
// the newest truth/state/command and per-hop latency from the provenance stamps.
//
//   measurement -> state    state.header.stamp - state.measurement_stamp  (transport + EKF)
//   state -> command        command.header.stamp - command.state_stamp     (transport + law)
//   command delivery        receive here - command.header.stamp            (transport)
//   measurement -> command  receive here - command.measurement_stamp       (end to end)
// All stamps are one host's system clock on loopback; across hosts they need PTP/NTP.
#include <cstdio>
#include <map>
#include <set>
#include <memory>
#include <mutex>
#include <string>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/config/json_file.hpp"

namespace harrier::services {

class StackMonitor {
 public:
  explicit StackMonitor(Participant& participant);
  ~StackMonitor();

  struct Snapshot {
    bool have_truth = false;
    msg::Truth truth;
    bool have_state = false;
    msg::StateEstimate state;
    bool have_command = false;
    msg::Command command;
    uint64_t commands = 0;
    uint64_t states = 0;
    uint64_t truths = 0;
  };
  Snapshot Get() const;

  /// Writes every truth sample, every trajectory of the owning planner, every command and
  /// every planner status as CSV lines (times relative to `epoch_ns`, the system clock).
  /// Empty paths: no trace. Throws std::runtime_error when a file cannot be opened.
  struct TracePaths {
    std::string truth, trajectory, command, planner_status;
  };
  void StartTrace(const TracePaths& paths, int64_t epoch_ns);
  void StopTrace();

  /// Newest status of each planner, by planner id.
  std::map<std::string, msg::PlannerStatus> PlannerStatuses() const;
  /// Per writer (the estimator's states, the tracker's commands, each planner's status):
  /// every customization version it said it had in force, and the newest.
  struct VersionsSeen {
    std::set<uint32_t> seen;
    uint32_t last = 0;
  };
  std::map<std::string, VersionsSeen> CustomizationVersions() const;
  /// Per writer (header.source) of truth, state, command and planner status: when its
  /// newest sample arrived [ns, system clock]. A process that is discovered but silent
  /// (a ghost left without a discovery server to retire it) shows here.
  std::map<std::string, int64_t> LastHeard() const;

  /// Starts (or restarts) the latency statistics.
  void ResetLatency();
  /// A table of p50 / p99 / max [ms] per hop.
  std::string LatencyReport() const;
  /// The same as a JSON object: per hop samples, p50_ms, p99_ms, max_ms.
  config::Json LatencyJson() const;
  double EndToEndP99Ms() const;

 private:
  mutable std::mutex mutex_;
  Snapshot snapshot_;
  SampleStats meas_to_state_ms_;
  SampleStats state_to_command_ms_;
  SampleStats command_delivery_ms_;
  SampleStats meas_to_command_ms_;
  std::unique_ptr<Reader<msg::TruthPubSubType>> truth_reader_;
  std::unique_ptr<Reader<msg::StateEstimatePubSubType>> state_reader_;
  std::unique_ptr<Reader<msg::CommandPubSubType>> command_reader_;
  std::unique_ptr<Reader<msg::TrajectoryPubSubType>> trajectory_reader_;
  std::unique_ptr<Reader<msg::PlannerStatusPubSubType>> status_reader_;
  std::map<std::string, msg::PlannerStatus> statuses_;
  std::map<std::string, int64_t> heard_ns_;
  std::map<std::string, VersionsSeen> versions_;
  void NoteVersion(const std::string& source, uint32_t version) {
    VersionsSeen& v = versions_[source];
    v.seen.insert(version);
    v.last = version;
  }
  std::FILE* truth_trace_ = nullptr;
  std::FILE* trajectory_trace_ = nullptr;
  std::FILE* command_trace_ = nullptr;
  std::FILE* status_trace_ = nullptr;
  int64_t trace_epoch_ns_ = 0;
};

}  // namespace harrier::services
