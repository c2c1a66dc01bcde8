#include "monitor.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

#include "harrier/services/topics.hpp"

namespace harrier::services {
namespace {

// A field any writer chooses (a trajectory source), made safe for the traces' unquoted
// CSV: a separator or line break in it would shift every later column.
std::string CsvField(const std::string& text) {
  std::string out = text;
  for (char& ch : out) {
    if (ch == ',' || ch == '\n' || ch == '\r' || ch == '"') ch = '_';
  }
  return out;
}

}  // namespace

StackMonitor::StackMonitor(Participant& participant) {
  ReaderCallbacks<msg::Truth> truth_cb;
  truth_cb.on_sample = [this](const msg::Truth& t, const ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    heard_ns_[t.header().source().to_string()] = info.receive_ns;
    snapshot_.truth = t;
    snapshot_.have_truth = true;
    ++snapshot_.truths;
    if (truth_trace_ != nullptr) {
      const auto& q = t.state();
      std::fprintf(truth_trace_, "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,%d,%d,%d,%s,%d\n",
                   1e-9 * static_cast<double>(t.sample_time_ns() - trace_epoch_ns_), q[0], q[1],
                   q[2], q[3], q[4], q[5], t.applied_input()[0], t.applied_input()[1],
                   t.armed() ? 1 : 0, t.safe_command_active() ? 1 : 0,
                   snapshot_.have_command ? static_cast<int>(snapshot_.command.mode()) : -1,
                   snapshot_.have_command ? CsvField(snapshot_.command.trajectory_source().to_string()).c_str() : "",
                   static_cast<int>(t.guard()));
    }
  };
  ReaderCallbacks<msg::StateEstimate> state_cb;
  state_cb.on_sample = [this](const msg::StateEstimate& s, const ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    heard_ns_[s.header().source().to_string()] = info.receive_ns;
    NoteVersion(s.header().source().to_string(), s.customization_version());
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
    heard_ns_[c.header().source().to_string()] = info.receive_ns;
    NoteVersion(c.header().source().to_string(), c.customization_version());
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
    if (command_trace_ != nullptr) {
      const auto& xd = c.reference_state();
      const auto& ud = c.reference_input();
      std::fprintf(command_trace_,
                   "%.6f,%d,%s,%llu,%.5f,%.5f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f\n",
                   1e-9 * static_cast<double>(info.receive_ns - trace_epoch_ns_),
                   static_cast<int>(c.mode()), CsvField(c.trajectory_source().to_string()).c_str(),
                   static_cast<unsigned long long>(c.trajectory_seq()), c.f_xb_n(), c.f_zb_n(),
                   xd[0], xd[1], xd[2], xd[3], xd[4], xd[5], ud[0], ud[1]);
    }
  };
  ReaderCallbacks<msg::Trajectory> trajectory_cb;
  trajectory_cb.on_sample = [this](const msg::Trajectory& t, const ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (trajectory_trace_ != nullptr) {
      std::fprintf(trajectory_trace_, "%.6f,%.6f,%s,%llu,%.6f,%.6f,%.3e,%u,%.6f,%d\n",
                   1e-9 * static_cast<double>(info.receive_ns - trace_epoch_ns_),
                   1e-9 * static_cast<double>(t.t_start_ns() - trace_epoch_ns_),
                   CsvField(t.header().source().to_string()).c_str(),
                   static_cast<unsigned long long>(t.header().seq()), t.solve_time_s(), t.cost(),
                   t.max_violation(), t.iterations(), t.horizon_s(), static_cast<int>(t.kind()));
    }
  };
  ReaderCallbacks<msg::PlannerStatus> status_cb;
  status_cb.on_sample = [this](const msg::PlannerStatus& s, const ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    heard_ns_[s.header().source().to_string()] = info.receive_ns;
    NoteVersion(s.planner_id().to_string(), s.customization_version());
    statuses_[s.planner_id().to_string()] = s;
    if (status_trace_ != nullptr) {
      std::fprintf(status_trace_, "%.6f,%s,%u,%d,%d,%d,%llu,%llu,%.6f,%.6g,%u,%u,%u\n",
                   1e-9 * static_cast<double>(info.receive_ns - trace_epoch_ns_),
                   CsvField(s.planner_id().to_string()).c_str(), s.ownership_strength(),
                   s.publishing() ? 1 : 0, s.ready() ? 1 : 0, static_cast<int>(s.last_status()),
                   static_cast<unsigned long long>(s.solves()),
                   static_cast<unsigned long long>(s.failures()), s.last_solve_time_s(),
                   s.last_cost(), s.customization_version(), s.refused_version(),
                   s.unflyable_version());
    }
  };
  truth_reader_ = std::make_unique<Reader<msg::TruthPubSubType>>(participant, topics::kTruth,
                                                                topics::kTruthReader, truth_cb);
  state_reader_ = std::make_unique<Reader<msg::StateEstimatePubSubType>>(
      participant, topics::kState, topics::kStateReader, state_cb);
  command_reader_ = std::make_unique<Reader<msg::CommandPubSubType>>(
      participant, topics::kCommand, topics::kCommandReader, command_cb);
  trajectory_reader_ = std::make_unique<Reader<msg::TrajectoryPubSubType>>(
      participant, topics::kTrajectory, topics::kTrajectoryReader, trajectory_cb);
  status_reader_ = std::make_unique<Reader<msg::PlannerStatusPubSubType>>(
      participant, topics::kPlannerStatus, topics::kPlannerStatusReader, status_cb);
}

StackMonitor::~StackMonitor() {
  // Readers first: no callback may run while the files close.
  truth_reader_.reset();
  state_reader_.reset();
  command_reader_.reset();
  trajectory_reader_.reset();
  status_reader_.reset();
  StopTrace();
}

void StackMonitor::StartTrace(const TracePaths& paths, int64_t epoch_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  trace_epoch_ns_ = epoch_ns;
  auto open = [](const std::string& path, const char* header) -> std::FILE* {
    if (path.empty()) return nullptr;
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) throw std::runtime_error("StackMonitor: cannot write '" + path + "'");
    std::fputs(header, f);
    return f;
  };
  truth_trace_ = open(paths.truth,
                      "t_s,x_m,z_m,theta_rad,x_dot_m_s,z_dot_m_s,theta_dot_rad_s,f_xb_n,f_zb_n,"
                      "armed,safe_command,mode,trajectory_source,guard\n");
  // kind: trajectory.idl TrajectoryKind (0 receding horizon, 1 forward flight).
  trajectory_trace_ = open(paths.trajectory,
                           "t_rx_s,t_start_s,source,seq,solve_time_s,cost,max_violation,"
                           "iterations,horizon_s,kind\n");
  command_trace_ = open(paths.command, "t_rx_s,mode,trajectory_source,trajectory_seq,f_xb_n,f_zb_n,x_d_m,z_d_m,"
                        "theta_d_rad,x_dot_d_mps,z_dot_d_mps,theta_dot_d_radps,f_xb_d_n,f_zb_d_n\n");
  // last_status: planner_status.idl SolveStatus (1 converged); solves and failures count
  // the hover and the forward flight solves together.
  status_trace_ = open(paths.planner_status,
                       "t_rx_s,planner_id,ownership_strength,publishing,ready,last_status,solves,"
                       "failures,last_solve_time_s,last_cost,customization_version,"
                       "refused_version,unflyable_version\n");
}

void StackMonitor::StopTrace() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (truth_trace_ != nullptr) std::fclose(truth_trace_);
  if (trajectory_trace_ != nullptr) std::fclose(trajectory_trace_);
  if (command_trace_ != nullptr) std::fclose(command_trace_);
  if (status_trace_ != nullptr) std::fclose(status_trace_);
  truth_trace_ = nullptr;
  trajectory_trace_ = nullptr;
  command_trace_ = nullptr;
  status_trace_ = nullptr;
}

std::map<std::string, msg::PlannerStatus> StackMonitor::PlannerStatuses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return statuses_;
}

std::map<std::string, StackMonitor::VersionsSeen> StackMonitor::CustomizationVersions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return versions_;
}

std::map<std::string, int64_t> StackMonitor::LastHeard() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return heard_ns_;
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

config::Json StackMonitor::LatencyJson() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const Row rows[] = {{"measurement_to_state", &meas_to_state_ms_},
                      {"state_to_command", &state_to_command_ms_},
                      {"command_delivery", &command_delivery_ms_},
                      {"measurement_to_command", &meas_to_command_ms_}};
  config::Json out = config::Json::object();
  for (const Row& r : rows) {
    out[r.name] = {{"samples", r.stats->count()},
                   {"p50_ms", r.stats->Percentile(50)},
                   {"p99_ms", r.stats->Percentile(99)},
                   {"max_ms", r.stats->Max()}};
  }
  return out;
}

double StackMonitor::EndToEndP99Ms() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return meas_to_command_ms_.Percentile(99);
}

}  // namespace harrier::services
