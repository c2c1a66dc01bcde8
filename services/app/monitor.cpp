#include "monitor.hpp"

#include <cstdio>

#include "harrier/services/topics.hpp"

namespace harrier::services {

StackMonitor::StackMonitor(Participant& participant) {
  ReaderCallbacks<msg::Truth> truth_cb;
  truth_cb.on_sample = [this](const msg::Truth& t, const ReceivedInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_.truth = t;
    snapshot_.have_truth = true;
    ++snapshot_.truths;
  };
  ReaderCallbacks<msg::StateEstimate> state_cb;
  state_cb.on_sample = [this](const msg::StateEstimate& s, const ReceivedInfo&) {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_.state = s;
    snapshot_.have_state = true;
    ++snapshot_.states;
    if (s.measurement_stamp_ns() > 0) {
      meas_to_state_ms_.Add(1e-6 * static_cast<double>(s.header().stamp_ns() - s.measurement_stamp_ns()));
    }
  };
  ReaderCallbacks<msg::Command> command_cb;
  command_cb.on_sample = [this](const msg::Command& c, const ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_.command = c;
    snapshot_.have_command = true;
    ++snapshot_.commands;
    command_delivery_ms_.Add(1e-6 * static_cast<double>(info.receive_ns - c.header().stamp_ns()));
    if (c.state_stamp_ns() > 0) {
      state_to_command_ms_.Add(1e-6 * static_cast<double>(c.header().stamp_ns() - c.state_stamp_ns()));
    }
    if (c.measurement_stamp_ns() > 0) {
      meas_to_command_ms_.Add(1e-6 * static_cast<double>(info.receive_ns - c.measurement_stamp_ns()));
    }
  };
  truth_reader_ = std::make_unique<Reader<msg::TruthPubSubType>>(participant, topics::kTruth,
                                                                topics::kTruthReader, truth_cb);
  state_reader_ = std::make_unique<Reader<msg::StateEstimatePubSubType>>(
      participant, topics::kState, topics::kStateReader, state_cb);
  command_reader_ = std::make_unique<Reader<msg::CommandPubSubType>>(
      participant, topics::kCommand, topics::kCommandReader, command_cb);
}

StackMonitor::Snapshot StackMonitor::Get() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshot_;
}

void StackMonitor::ResetLatency() {
  std::lock_guard<std::mutex> lock(mutex_);
  meas_to_state_ms_ = SampleStats();
  state_to_command_ms_ = SampleStats();
  command_delivery_ms_ = SampleStats();
  meas_to_command_ms_ = SampleStats();
}

namespace {
struct Row {
  const char* name;
  const SampleStats* stats;
};
}  // namespace

std::string StackMonitor::LatencyReport() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Row rows[] = {{"measurement -> state", &meas_to_state_ms_},
                      {"state -> command", &state_to_command_ms_},
                      {"command delivery", &command_delivery_ms_},
                      {"measurement -> command", &meas_to_command_ms_}};
  std::string out = "hop                        samples   p50 [ms]   p99 [ms]   max [ms]\n";
  char line[160];
  for (const Row& r : rows) {
    std::snprintf(line, sizeof(line), "%-24s %9zu %10.3f %10.3f %10.3f\n", r.name,
                  r.stats->count(), r.stats->Percentile(50), r.stats->Percentile(99),
                  r.stats->Max());
    out += line;
  }
  return out;
}

std::string StackMonitor::LatencyJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Row rows[] = {{"measurement_to_state", &meas_to_state_ms_},
                      {"state_to_command", &state_to_command_ms_},
                      {"command_delivery", &command_delivery_ms_},
                      {"measurement_to_command", &meas_to_command_ms_}};
  std::string out = "{";
  char item[200];
  bool first = true;
  for (const Row& r : rows) {
    std::snprintf(item, sizeof(item),
                  "%s\"%s\": {\"samples\": %zu, \"p50_ms\": %.4f, \"p99_ms\": %.4f, \"max_ms\": %.4f}",
                  first ? "" : ", ", r.name, r.stats->count(), r.stats->Percentile(50),
                  r.stats->Percentile(99), r.stats->Max());
    out += item;
    first = false;
  }
  return out + "}";
}

double StackMonitor::EndToEndP99Ms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return meas_to_command_ms_.Percentile(99);
}

}  // namespace harrier::services
