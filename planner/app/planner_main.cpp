// planner: receding horizon control with a CLF terminal cost (paper sec. 3.2, 5.3).
// Solves from the newest state estimate, publishes the trajectory, and starts the next
// solve at once (t_{i+1} = t_i + delta_c(i), Fig. 7), capped by max_rate_hz. Each solve
// is warm-started from the previous one; its initial input is tied to the previous
// trajectory's input at t_i. A failed or non-converged solve is never published as a
// trajectory: it is counted and reported in the planner status, and the tracker keeps
// the last good trajectory or falls back to hover.
//
// Fault injection (failover tests): SIGUSR1 makes every solve fail (reported as
// SOLVE_STATUS_INJECTED_FAILURE, nothing published) until SIGUSR2. A solve whose result
// would arrive older than max_state_age_s + 250 ms (the process was stopped mid-solve)
// is dropped, and a loop that stalled for longer than 0.5 s warms up again before it
// publishes: a resumed or restarted planner never publishes a stale plan, and takes
// ownership only once it is current.
//
// Keep-alive: while a solve runs, a second thread republishes the newest converged plan
// every 20 ms (same plan, next sequence number), so that a healthy primary whose solve
// takes longer than the 50 ms trajectory deadline keeps ownership, and ownership moves
// only when the planner is dead, hung or failing: a failed solve, a stop or a plan older
// than 250 ms ends the republishing, and the deadline hands the vehicle to the standby.
//
// Customization (customization.idl): the newest version received is validated against the
// start-up config and the newest estimate (a keep-out region must not contain the vehicle)
// and applied between two solves; the status carries the version in force, or the newest
// refused version and why (the previous version then stays in force).
//
// Forward flight (mission mode FORWARD_FLIGHT, paper sec. 5.2): a minimum-time plan to
// steady flight at the commanded velocity and altitude every replan_period_s (2 s) and at
// once on a new command (forward_flight_planner.hpp), on the same topic with the same
// ownership; the keep-alive sends it for its whole replan period.
//
// The policy (which planner flies, the customization in force, what may be published) is
// planner::PlannerCore (planner_core.hpp); this file holds the DDS entities, the threads
// and the log lines.
//
// Rejoin: after rejoin_after_silence_s without an estimate, or a stall of its own loop of
// rejoin_after_stall_s, the node is torn down and built again with a new DDS participant,
// keeping the mission and the customization in force. The others dropped the old one on lease expiry, and
// with initial peers a dropped participant whose link returns is not always matched
// again; a new participant is discovered as at start-up.
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>


#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "harrier/config/config.hpp"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/planner/planner_core.hpp"
#include "harrier/services/conversions.hpp"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/services/trajectory_conversions.hpp"
#include "planner_io.hpp"
#include "planner_settings.hpp"

namespace harrier::planner {
namespace {

std::atomic<bool> g_inject_failure{false};
extern "C" void OnInjectSignal(int sig) { g_inject_failure.store(sig == SIGUSR1); }

namespace topics = services::topics;
using services::NowNs;

// What the listener threads hand to the solve loop.
struct Inbox {
  std::mutex mutex;
  std::condition_variable new_state;  // notified on every accepted estimate
  std::optional<model::StateVector> state;
  int64_t state_time_ns = 0;
  int64_t received_ns = 0;  // local clock; 0: no estimate yet
  uint64_t estimates = 0;   // accepted since start
  MissionInput mission;
  std::optional<model::Customization> customization;  // newest received, not yet taken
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

// Raises the calling thread one step above the solve loop. Under SCHED_FIFO a thread of
// equal priority waits until the running one blocks: a long solve on each core (both
// planners, a cold Lyapunov check) would starve the keep-alive past the 50 ms deadline.
void RaiseAboveSolveLoop() {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) == 0 && policy == SCHED_FIFO) {
    param.sched_priority = std::min(param.sched_priority + 1, sched_get_priority_max(SCHED_FIFO));
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) != 0) {
      spdlog::warn("keep-alive thread: SCHED_FIFO {} refused", param.sched_priority);
    }
  }
}

void InstallInjectionSignals() {
  struct sigaction inject {};
  inject.sa_handler = OnInjectSignal;
  sigemptyset(&inject.sa_mask);
  sigaction(SIGUSR1, &inject, nullptr);
  sigaction(SIGUSR2, &inject, nullptr);
}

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
  PlannerNode(const services::NodeOptions& node, const NodeSettings& settings, bool rejoining,
              const Carried& carried = {})
      : settings_(settings),
        core_(settings.core, NowNs(), NowNs),  // throws on a bad config
        participant_(services::MakeParticipantOptions(node)),
        trajectory_writer_(participant_, topics::kTrajectory, topics::kTrajectoryWriter,
                           [&](services::fdds::DataWriterQos& qos) {
                             qos.ownership_strength().value = settings.ownership_strength;
                           }),
        status_writer_(participant_, topics::kPlannerStatus, topics::kPlannerStatusWriter),
        mission_reader_(participant_, topics::kMission, topics::kMissionReader, MissionCallbacks()),
        customization_reader_(participant_, topics::kCustomization, topics::kCustomizationReader,
                              CustomizationCallbacks()),
        state_reader_(participant_, topics::kState, topics::kStateReader, StateCallbacks()),
        shared_(settings.keepalive_period_s) {
    out_.vehicle_id(settings.vehicle_id);
    out_.planner_id(node.name);
    status_.planner_id(node.name);
    status_.ownership_strength(settings.ownership_strength);
    status_.vehicle_id(settings.vehicle_id);
    if (rejoining) {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      if (inbox_.received_ns == 0) inbox_.received_ns = NowNs();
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
  void LogSummary() {
    uint64_t estimates = 0;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      estimates = inbox_.estimates;
    }
    LogStopping(core_, {solve_ms_, prepare_ms_, overhead_ms_, shared_.keepalive.republished(),
                        status_writer_.published(), estimates});
  }
  /// The mission and customization in force, for a node that joins the domain again.
  Carried Carry() {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    return Carried{inbox_.mission, core_.in_force()};
  }

 private:
  services::ReaderCallbacks<msg::StateEstimate> StateCallbacks();
  services::ReaderCallbacks<msg::Mission> MissionCallbacks();
  services::ReaderCallbacks<msg::Customization> CustomizationCallbacks();
  void ApplyCustomization(const std::optional<Estimate>& estimate);
  void RefuseCustomization(uint32_t version, const std::string& reason);
  void KeepAliveLoop();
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
  PlannerCore core_;
  services::LogThrottle hover_blocked_log_{2.0};
  services::Participant participant_;
  services::Writer<msg::TrajectoryPubSubType> trajectory_writer_;
  services::Writer<msg::PlannerStatusPubSubType> status_writer_;
  Inbox inbox_;  // before the readers, whose callbacks fill it
  services::Reader<msg::MissionPubSubType> mission_reader_;
  services::Reader<msg::CustomizationPubSubType> customization_reader_;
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

services::ReaderCallbacks<msg::StateEstimate> PlannerNode::StateCallbacks() {
  services::ReaderCallbacks<msg::StateEstimate> cb;
  cb.on_sample = [this](const msg::StateEstimate& s, const services::ReceivedInfo&) {
    if (!s.valid()) return;
    const model::StateVector x = services::FromMsg(s);
    if (!x.allFinite()) return;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      inbox_.state = x;
      inbox_.state_time_ns = s.sample_time_ns();
      inbox_.received_ns = NowNs();
      ++inbox_.estimates;
    }
    inbox_.new_state.notify_one();
  };
  return cb;
}

services::ReaderCallbacks<msg::Mission> PlannerNode::MissionCallbacks() {
  services::ReaderCallbacks<msg::Mission> cb;
  cb.on_sample = [this](const msg::Mission& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != settings_.vehicle_id) return;
    MissionInput mission;
    const std::string bad = MissionFromMsg(m, settings_.core.forward.mpc, &mission);
    if (!bad.empty()) {
      spdlog::warn("refused mission {}: {}", m.mission_id(), bad);
      return;
    }
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    inbox_.mission = mission;
    LogMission(m.mission_id(), mission);
  };
  return cb;
}

services::ReaderCallbacks<msg::Customization> PlannerNode::CustomizationCallbacks() {
  services::ReaderCallbacks<msg::Customization> cb;
  cb.on_sample = [this](const msg::Customization& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != settings_.vehicle_id) return;
    model::Customization c;
    std::string error;
    const bool ok = services::FromMsg(m, &c, &error);
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    if (ok) {
      inbox_.customization = std::move(c);
    } else {
      inbox_.malformed_version = m.version();
      inbox_.malformed_reason = error;
    }
  };
  return cb;
}

// On the status at once: `version` refused, the version in force unchanged.
void PlannerNode::RefuseCustomization(uint32_t version, const std::string& reason) {
  status_.refused_version(version);
  status_.refused_reason(reason.substr(0, 160));
  next_status_ns_ = 0;
  spdlog::warn("customization {} refused ({} stays in force): {}", version,
               status_.customization_version(), reason);
}

// Between two solves: the newest customization received, handed to the core.
void PlannerNode::ApplyCustomization(const std::optional<Estimate>& estimate) {
  std::optional<model::Customization> next;
  {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    if (inbox_.malformed_version != 0) {
      RefuseCustomization(inbox_.malformed_version, inbox_.malformed_reason);
      inbox_.malformed_version = 0;
    }
    // The keep-out rules need the vehicle's position: wait for an estimate.
    if (!estimate || !inbox_.customization) return;
    next = std::move(inbox_.customization);
    inbox_.customization.reset();
  }
  const PlannerCustomizationOutcome o = core_.OnCustomization(*next, *estimate);
  if (o.kind == PlannerCustomizationOutcome::Kind::kRefused) RefuseCustomization(o.version, o.reason);
  if (o.kind != PlannerCustomizationOutcome::Kind::kApplied) return;
  status_.customization_version(o.version);
  next_status_ns_ = 0;  // say so at once
  LogApplied(o, core_);
}

void PlannerNode::KeepAliveLoop() {
  RaiseAboveSolveLoop();
  const auto poll = std::chrono::microseconds(
      static_cast<int64_t>(std::min(5e3, 0.5e6 * settings_.keepalive_period_s)));
  // This thread sleeps a few ms at a time at a priority above the solves, so oversleeping
  // by long is the whole process frozen; the solve loop, whose solves may last their
  // budget, cannot tell. Only the sleep is measured: waiting for the mutex or inside a
  // publish is not a freeze.
  for (;;) {
    const auto asleep = std::chrono::steady_clock::now();
    if (stop_.load() || services::WaitForShutdown(poll)) break;
    const double over_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - asleep - poll).count();
    std::lock_guard<std::mutex> lock(shared_.mutex);
    if (settings_.rejoin_after_stall_s > 0.0 && over_s > settings_.rejoin_after_stall_s) {
      frozen_s_.store(over_s);
      shared_.keepalive.Stop();  // the plan from before the freeze is not sent again
    }
    if (shared_.keepalive.Due(NowNs())) trajectory_writer_.Publish(shared_.plan);
  }
}

void PlannerNode::PublishStatusIfDue(int64_t now_ns) {
  if (now_ns < next_status_ns_) return;
  next_status_ns_ = now_ns + static_cast<int64_t>(1e9 / settings_.status_rate_hz);
  status_.publishing(core_.publishing());
  status_.ready(core_.ready());
  status_.solves(core_.solves());
  status_.failures(core_.failures());
  status_writer_.Publish(status_);
}

void PlannerNode::Handle(const CoreStep& core_step, int64_t now_ns) {
  const PlanStep& step = core_step.step;
  const PlannerSolution& solution = step.solution;
  solve_ms_.Add(1e3 * solution.solve_time_s);
  status_.last_status(core_.injecting() ? msg::SOLVE_STATUS_INJECTED_FAILURE : ToMsgStatus(solution.status));
  status_.last_solve_time_s(solution.solve_time_s);
  status_.last_cost(solution.cost);
  if (step.stop_keepalive()) StopKeepAlive();
  if (core_step.ready_changed) next_status_ns_ = 0;  // say so at once
  if (core_step.feasibility_changed) {
    const FeasibilityWatch& f = core_.feasibility();
    status_.unflyable_version(f.version());
    status_.unflyable_reason(f.reason().substr(0, 160));
    next_status_ns_ = 0;
  }
  LogStep(core_step, core_, now_ns, &fail_log_);
  if (step.outcome != StepOutcome::kPublish) return;
  out_.t_start_ns(step.t0_ns);
  out_.cost(solution.cost);
  out_.max_violation(solution.max_violation);
  out_.solve_time_s(solution.solve_time_s);
  out_.iterations(static_cast<uint32_t>(solution.outer_iterations));
  out_.kind(core_.forward_flight() ? msg::TRAJECTORY_KIND_FORWARD_FLIGHT : msg::TRAJECTORY_KIND_RECEDING_HORIZON);
  out_.stands_for_s(core_step.stands_for_s);
  std::lock_guard<std::mutex> lock(shared_.mutex);
  trajectory_writer_.Publish(out_);
  shared_.plan = out_;
  shared_.keepalive.Published(step.t0_ns, NowNs(), core_step.stands_for_s);
}

LoopEnd PlannerNode::Loop() {
  const int64_t silence_ns = static_cast<int64_t>(1e9 * settings_.rejoin_after_silence_s);
  const auto min_period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / settings_.max_rate_hz));
  const bool real_time = settings_.core.hover.real_time_iterations;
  const int64_t estimate_period_ns = static_cast<int64_t>(1e9 * settings_.estimate_period_s);
  // The checked plan as its message; one the message cannot carry is a failed solve.
  const PlannerCore::Serializer to_msg = [this](const PlannerSolution& s, std::string* error) {
    return services::ToMsg(s.trajectory, &out_, error);
  };
  auto last_loop = std::chrono::steady_clock::now();
  while (!services::ShutdownRequested()) {
    const auto loop_start = std::chrono::steady_clock::now();
    const bool was_publishing = core_.publishing();
    const double stall_s = std::chrono::duration<double>(loop_start - last_loop).count();
    if (const double frozen_s = frozen_s_.exchange(0.0); frozen_s > 0.0) {
      spdlog::warn("the process was frozen for {:.0f} ms (stopped or starved): leaving the domain "
                   "to join it again (peers may have dropped this participant)", 1e3 * frozen_s);
      return LoopEnd::kRejoin;
    }
    if (core_.OnLoopStart(stall_s)) {
      if (was_publishing) spdlog::warn("loop stalled for {:.0f} ms: warming up again before publishing", 1e3 * stall_s);
      StopKeepAlive();
    }
    last_loop = loop_start;
    if (core_.SetInjectedFailure(g_inject_failure.load())) {
      spdlog::warn(core_.injecting() ? "failure injection ON: every solve fails" : "failure injection OFF");
    }
    std::optional<Estimate> estimate;
    MissionInput mission;
    int64_t received_ns = 0;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      if (inbox_.state) estimate = Estimate{*inbox_.state, inbox_.state_time_ns};
      mission = inbox_.mission;
      received_ns = inbox_.received_ns;
    }
    ApplyCustomization(estimate);
    const int64_t now_ns = NowNs();
    if (silence_ns > 0 && received_ns > 0 && now_ns - received_ns > silence_ns) {
      spdlog::warn("no estimate for {:.2f} s: leaving the domain to join it again",
                   1e-9 * static_cast<double>(now_ns - received_ns));
      return LoopEnd::kRejoin;
    }
    PublishStatusIfDue(now_ns);
    const CoreStep step = core_.Step(estimate, mission, now_ns, to_msg);
    LogMode(step, now_ns, &hover_blocked_log_);
    const StepOutcome outcome = step.step.outcome;
    if (outcome == StepOutcome::kNoEstimate || outcome == StepOutcome::kStaleEstimate ||
        outcome == StepOutcome::kNotDue) {
      NoteOverhead(loop_start, 0.0);
      services::WaitForShutdown(std::chrono::milliseconds(2));
      continue;
    }
    Handle(step, now_ns);
    NoteOverhead(loop_start, step.step.solution.solve_time_s);
    if (outcome == StepOutcome::kFailed && settings_.failure_backoff_s > 0.0) {
      services::WaitForShutdown(std::chrono::nanoseconds(static_cast<int64_t>(1e9 * settings_.failure_backoff_s)));
    }
    if (real_time && !step.mode.forward_flight) {
      // Between estimates: prepare the next iteration, then wait for its estimate.
      if (outcome == StepOutcome::kPublish || outcome == StepOutcome::kWarmingUp) {
        prepare_ms_.Add(1e3 * core_.Prepare(step.step.t0_ns + estimate_period_ns));
      }
      WaitForEstimateAfter(step.step.t0_ns);
    } else {
      std::this_thread::sleep_until(loop_start + min_period);
    }
    last_loop = std::chrono::steady_clock::now();
  }
  return LoopEnd::kShutdown;
}

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::Planner>(node.config_path, node.config_overrides);
  NodeSettings settings;
  try {
    settings = FromConfig(config);
  } catch (const config::ConfigError& e) {
    throw config::ConfigError("invalid configuration:\n" + node.config_path + ": " + e.what());
  }
  LogSettings(settings);
  InstallInjectionSignals();
  Carried carried;
  for (uint64_t joins = 1;; ++joins) {
    PlannerNode planner(node, settings, /*rejoining=*/joins > 1, carried);
    const LoopEnd end = planner.Loop();
    planner.LogSummary();
    if (end == LoopEnd::kShutdown) return services::kExitOk;
    carried = planner.Carry();
    spdlog::info("joining the domain again (participant {}){}", joins + 1,
                 carried.mission.has_mission ? " with the mission in force" : "");
  }
}

}  // namespace
}  // namespace harrier::planner

int main(int argc, char** argv) {
  return harrier::services::RunNode(
      "planner", argc, argv, /*config_required=*/true, nullptr, harrier::planner::Run);
}
