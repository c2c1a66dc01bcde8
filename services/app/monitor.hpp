#pragma once
// Passive observer of a running stack, shared by harrier_launch and harrier_latency:
// the newest truth/state/command and per-hop latency from the provenance stamps.
//
//   measurement -> state    state.header.stamp - state.measurement_stamp  (transport + EKF)
//   state -> command        command.header.stamp - command.state_stamp     (transport + law)
//   command delivery        receive here - command.header.stamp            (transport)
//   measurement -> command  receive here - command.measurement_stamp       (end to end)
// All stamps are one host's system clock on loopback; across hosts they need PTP/NTP.
#include <memory>
#include <mutex>
#include <string>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"

namespace harrier::services {

class StackMonitor {
 public:
  explicit StackMonitor(Participant& participant);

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

  /// Starts (or restarts) the latency statistics.
  void ResetLatency();
  /// A table of p50 / p99 / max [ms] per hop.
  std::string LatencyReport() const;
  /// The same as a JSON object.
  std::string LatencyJson() const;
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
};

}  // namespace harrier::services
