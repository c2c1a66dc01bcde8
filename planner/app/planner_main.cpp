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
// Rejoin: after rejoin_after_silence_s without an estimate, or a stall of its own loop of
// rejoin_after_stall_s, the node is torn down and built again with a new DDS participant,
// keeping the mission and the customization in force. The others dropped the old one on lease expiry, and
// with initial peers a dropped participant whose link returns is not always matched
// again; a new participant is discovered as at start-up.
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/planner/feasibility_watch.hpp"
#include "harrier/planner/forward_flight_planner.hpp"
#include "harrier/planner/plan_check.hpp"
#include "harrier/planner/receding_horizon_planner.hpp"
#include "harrier/services/conversions.hpp"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/services/trajectory_conversions.hpp"
#include "planner_config.pb.h"

namespace harrier::planner {
namespace {

std::atomic<bool> g_inject_failure{false};
bool g_real_time_flag = false;  // --real-time-iterations
extern "C" void OnInjectSignal(int sig) { g_inject_failure.store(sig == SIGUSR1); }

namespace topics = services::topics;
using services::NowNs;

struct NodeSettings {
  RecedingHorizonConfig planner;
  ForwardFlightPlannerConfig forward;
  uint32_t vehicle_id = 0;
  uint32_t ownership_strength = 10;
  double max_rate_hz = 100.0;
  double status_rate_hz = 10.0;
  double rejoin_after_silence_s = 1.5;
  double rejoin_after_stall_s = 0.5;
  double failure_backoff_s = 0.05;
  double estimate_period_s = 0.005;
  double keepalive_period_s = 0.02;
};

constexpr double kDefaultMaxSolveTimeS = 0.2;  // planner_config.proto: max_solve_time_s
constexpr double kDefaultForwardSolveTimeS = 0.5;  // ForwardFlight.max_solve_time_s

ForwardFlightPlannerConfig ForwardFromConfig(const config::Planner& c, const HoverMpcConfig& mpc) {
  ForwardFlightPlannerConfig s;
  s.mpc.params = mpc.params;
  s.mpc.solver.constraint_tolerance = mpc.solver.constraint_tolerance;
  const config::ForwardFlight& f = c.forward_flight();
  if (f.has_replan_period_s()) s.replan_period_s = f.replan_period_s();
  if (f.has_num_breakpoints()) s.mpc.num_breakpoints = static_cast<int>(f.num_breakpoints());
  if (f.has_intermediate_points()) s.mpc.intermediate_points = static_cast<int>(f.intermediate_points());
  if (f.has_fxb_min_n()) s.mpc.fxb_min_n = f.fxb_min_n();
  if (f.has_fxb_max_n()) s.mpc.fxb_max_n = f.fxb_max_n();
  if (f.has_fzb_max_abs_n()) {
    s.mpc.fzb_min_n = -f.fzb_max_abs_n();
    s.mpc.fzb_max_n = f.fzb_max_abs_n();
  }
  if (f.has_max_velocity_mps()) s.mpc.max_velocity_mps = f.max_velocity_mps();
  if (f.has_max_z_excursion_m()) s.mpc.max_z_excursion_m = f.max_z_excursion_m();
  if (f.has_input_weight()) s.mpc.input_weight = f.input_weight();
  if (f.has_min_horizon_s()) s.mpc.min_horizon_s = f.min_horizon_s();
  if (f.has_tie_initial_input()) s.mpc.tie_initial_input = f.tie_initial_input();
  s.mpc.solver.max_solve_time_s = f.has_max_solve_time_s() ? f.max_solve_time_s() : kDefaultForwardSolveTimeS;
  if (c.has_max_state_age_s()) s.max_state_age_s = c.max_state_age_s();
  return s;
}

// The forward flight problem under a customization's condition: its model and bounds.
ForwardFlightPlannerConfig CustomizedForward(const ForwardFlightPlannerConfig& base,
                                             const model::Customization& c) {
  ForwardFlightPlannerConfig s = base;
  s.mpc.params = model::Customized(base.mpc.params, c);
  if (c.fxb_bounds) {
    s.mpc.fxb_min_n = c.fxb_bounds->min_n;
    s.mpc.fxb_max_n = c.fxb_bounds->max_n;
  }
  if (c.fzb_bounds) {
    s.mpc.fzb_min_n = c.fzb_bounds->min_n;
    s.mpc.fzb_max_n = c.fzb_bounds->max_n;
  }
  return s;
}

// The bounds a forward flight plan is checked against on the fine grid (no environment:
// the forward flight problem has none).
HoverMpcConfig ForwardCheckConfig(const ForwardFlightConfig& f) {
  HoverMpcConfig c;
  c.params = f.params;
  c.fxb_min_n = f.fxb_min_n;
  c.fxb_max_n = f.fxb_max_n;
  c.fzb_min_n = f.fzb_min_n;
  c.fzb_max_n = f.fzb_max_n;
  return c;
}

NodeSettings FromConfig(const config::Planner& c) {
  NodeSettings s;
  s.planner.mpc.params = config::FromConfig(c.fan());
  if (c.has_horizon_s()) s.planner.mpc.horizon_s = c.horizon_s();
  if (c.has_num_breakpoints()) s.planner.mpc.num_breakpoints = static_cast<int>(c.num_breakpoints());
  if (c.has_spline_order()) s.planner.mpc.spline.order = static_cast<int>(c.spline_order());
  if (c.has_spline_intervals()) s.planner.mpc.spline.intervals = static_cast<int>(c.spline_intervals());
  if (c.has_spline_multiplicity()) s.planner.mpc.spline.multiplicity = static_cast<int>(c.spline_multiplicity());
  if (c.has_intermediate_points()) s.planner.mpc.intermediate_points = static_cast<int>(c.intermediate_points());
  s.planner.mpc.q_diag = config::VectorOr<6>(c.q_diag(), s.planner.mpc.q_diag);
  s.planner.mpc.r_diag = config::VectorOr<2>(c.r_diag(), s.planner.mpc.r_diag);
  if (c.has_clf_gamma()) s.planner.mpc.clf_gamma = c.clf_gamma();
  if (c.has_terminal_cost() && !c.terminal_cost()) s.planner.mpc.clf_gamma = 0.0;
  if (c.has_fxb_min_n()) s.planner.mpc.fxb_min_n = c.fxb_min_n();
  if (c.has_fxb_max_n()) s.planner.mpc.fxb_max_n = c.fxb_max_n();
  if (c.has_tie_initial_input()) s.planner.mpc.tie_initial_input = c.tie_initial_input();
  if (c.has_constraint_tolerance()) s.planner.mpc.solver.constraint_tolerance = c.constraint_tolerance();
  s.planner.mpc.solver.max_solve_time_s = c.has_max_solve_time_s() ? c.max_solve_time_s() : kDefaultMaxSolveTimeS;
  if (c.has_cold_check_ratio()) s.planner.mpc.cold_check_ratio = c.cold_check_ratio();
  if (c.has_cold_check_floor()) s.planner.mpc.cold_check_floor = c.cold_check_floor();
  if (c.has_max_z_excursion_m()) s.planner.mpc.max_z_excursion_m = c.max_z_excursion_m();
  if (c.has_fzb_max_abs_n()) {
    s.planner.mpc.fzb_min_n = -c.fzb_max_abs_n();
    s.planner.mpc.fzb_max_n = c.fzb_max_abs_n();
  }
  s.vehicle_id = c.vehicle_id();
  if (c.has_ownership_strength()) s.ownership_strength = c.ownership_strength();
  if (c.has_max_rate_hz()) s.max_rate_hz = c.max_rate_hz();
  if (c.has_warmup_solves()) s.planner.warmup_solves = static_cast<int>(c.warmup_solves());
  if (c.has_max_state_age_s()) s.planner.max_state_age_s = c.max_state_age_s();
  if (c.has_status_rate_hz()) s.status_rate_hz = c.status_rate_hz();
  if (c.has_rejoin_after_silence_s()) s.rejoin_after_silence_s = c.rejoin_after_silence_s();
  if (c.has_rejoin_after_stall_s()) s.rejoin_after_stall_s = c.rejoin_after_stall_s();
  s.forward = ForwardFromConfig(c, s.planner.mpc);
  if (c.has_failure_backoff_s()) s.failure_backoff_s = c.failure_backoff_s();
  s.planner.real_time_iterations = c.real_time_iterations();
  if (c.has_estimate_period_s()) s.estimate_period_s = c.estimate_period_s();
  if (c.has_rti_max_violation()) s.planner.mpc.rti_max_violation = c.rti_max_violation();
  if (c.has_keepalive_period_s()) s.keepalive_period_s = c.keepalive_period_s();
  return s;
}

msg::SolveStatus ToMsgStatus(ntg::NtgStatus status) {
  switch (status) {
    case ntg::NtgStatus::kConverged:
      return msg::SOLVE_STATUS_CONVERGED;
    case ntg::NtgStatus::kMaxIterations:
      return msg::SOLVE_STATUS_NOT_CONVERGED;
    case ntg::NtgStatus::kTimeLimit:
      return msg::SOLVE_STATUS_TIME_LIMIT;
    default:
      return msg::SOLVE_STATUS_FAILED;
  }
}

// What the listener threads hand to the solve loop.
struct Inbox {
  std::mutex mutex;
  std::condition_variable new_state;  // notified on every accepted estimate
  std::optional<model::StateVector> state;
  int64_t state_time_ns = 0;
  int64_t received_ns = 0;  // local clock; 0: no estimate yet
  uint64_t estimates = 0;   // accepted since start
  HoverTarget target;
  bool has_mission = false;     // until one arrives, the vehicle holds where it was first seen
  bool forward_flight = false;  // the mission's mode
  ForwardFlightCommand forward_command;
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
  bool has_mission = false;
  HoverTarget target;
  bool forward_flight = false;
  ForwardFlightCommand forward_command;
  std::optional<model::Customization> customization;
};

// The DDS side of the planner: inputs into the inbox, RecedingHorizonPlanner's steps out as
// trajectories and status, and the keep-alive thread.
class PlannerNode {
 public:
  // rejoining: silence counts from now, so a node that never hears an estimate (the link
  // is still down) joins again too.
  PlannerNode(const services::NodeOptions& node, const NodeSettings& settings, bool rejoining,
              const Carried& carried = {})
      : settings_(settings),
        planner_(settings.planner, NowNs(), NowNs),  // throws on a bad config
        forward_(std::make_unique<ForwardFlightPlanner>(settings.forward, NowNs())),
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
      if (!inbox_.has_mission && carried.has_mission) {
        inbox_.has_mission = true;
        inbox_.target = carried.target;
        inbox_.forward_flight = carried.forward_flight;
        inbox_.forward_command = carried.forward_command;
      }
      if (!inbox_.customization && carried.customization) inbox_.customization = carried.customization;
    }
    keepalive_thread_ = std::thread([this] { KeepAliveLoop(); });
  }
  ~PlannerNode() {
    stop_.store(true);
    if (keepalive_thread_.joinable()) keepalive_thread_.join();
  }

  LoopEnd Loop();
  void LogSummary();
  /// The mission and customization in force, for a node that joins the domain again.
  Carried Carry() {
    Carried c;
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    c.has_mission = inbox_.has_mission;
    c.target = inbox_.target;
    c.forward_flight = inbox_.forward_flight;
    c.forward_command = inbox_.forward_command;
    c.customization = in_force_;
    return c;
  }

 private:
  services::ReaderCallbacks<msg::StateEstimate> StateCallbacks();
  services::ReaderCallbacks<msg::Mission> MissionCallbacks();
  services::ReaderCallbacks<msg::Customization> CustomizationCallbacks();
  void ApplyCustomization(const std::optional<Estimate>& estimate);
  void RefuseCustomization(uint32_t version, const std::string& reason);
  void KeepAliveLoop();
  void PublishStatusIfDue(int64_t now_ns);
  void Handle(const PlanStep& step, int64_t now_ns, const PlannerCounters& counters);
  PlanStep ForwardStep(const std::optional<Estimate>& estimate, const ForwardFlightCommand& command,
                       int64_t now_ns);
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
  RecedingHorizonPlanner planner_;
  std::unique_ptr<ForwardFlightPlanner> forward_;  // replaced by a customization
  bool in_forward_flight_ = false;
  ForwardFlightCommand forward_command_;  // the last one flown
  std::string hover_blocked_;  // why hover cannot be flown under the version in force
  bool ready_ = false;          // the last solve was published (planner_status.ready)
  std::optional<model::Customization> in_force_;  // the customization applied last
  std::optional<HoverTarget> hold_target_;  // before any mission
  services::LogThrottle hover_blocked_log_{2.0};
  FeasibilityWatch feasibility_;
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
  services::SampleStats solve_ms_;
  services::SampleStats prepare_ms_;  // real-time iterations' preparations
  services::SampleStats overhead_ms_;  // NoteOverhead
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
    if (!std::isfinite(m.target_x_m()) || !std::isfinite(m.target_z_m())) {
      spdlog::warn("refused mission {}: non-finite target", m.mission_id());
      return;
    }
    const bool forward = m.mode() == msg::MISSION_MODE_FORWARD_FLIGHT;
    const ForwardFlightCommand command{m.forward_velocity_mps(), m.forward_z_m()};
    const std::string bad = forward ? settings_.forward.mpc.ValidateCommand(command) : "";
    if (!bad.empty()) {
      spdlog::warn("refused mission {}: forward flight command.{}", m.mission_id(), bad);
      return;
    }
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    inbox_.target = HoverTarget{m.target_x_m(), m.target_z_m()};
    inbox_.has_mission = true;
    inbox_.forward_flight = forward;
    if (forward) inbox_.forward_command = command;
    if (forward) {
      spdlog::info("mission {}: forward flight at {:.2f} m/s, z {:.3f} m", m.mission_id(),
                   command.velocity_mps, command.z_m);
    } else {
      spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", m.mission_id(), m.target_x_m(),
                   m.target_z_m());
    }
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

// Between two solves: the newest customization received, validated and applied.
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
  if (next->version == status_.customization_version()) return;
  const model::StateVector& x = estimate->x;
  std::string reason = model::Validate(*next, x(model::kX), x(model::kZ));
  std::unique_ptr<ForwardFlightPlanner> forward;
  if (reason.empty()) {
    try {
      forward = std::make_unique<ForwardFlightPlanner>(CustomizedForward(settings_.forward, *next), NowNs());
      if (in_forward_flight_) {
        const std::string bad = forward->config().mpc.ValidateCommand(forward_command_);
        if (!bad.empty()) reason = "forward flight command." + bad;
      }
    } catch (const std::invalid_argument& e) {
      reason = e.what();
    }
  }
  // Hover under the new version: required in hover; in forward flight a condition that
  // leaves no hover (a damaged flap: F_Xb^max at or below m g_eff) is applied to forward
  // flight, and hover stays unavailable until a version allows it again.
  std::string hover_reason;
  if (reason.empty()) {
    hover_reason = ValidateCustomization(settings_.planner.mpc, *next, x(model::kX), x(model::kZ));
    if (hover_reason.empty()) hover_reason = planner_.Reconfigure(Customized(settings_.planner.mpc, *next));
    if (!hover_reason.empty() && !in_forward_flight_) reason = hover_reason;
  }
  if (!reason.empty()) {
    RefuseCustomization(next->version, reason);
    return;
  }
  forward_ = std::move(forward);
  feasibility_.Applied(next->version);
  in_force_ = *next;
  if (!hover_reason.empty()) {
    spdlog::warn("customization {}: applied to forward flight; hover unavailable under it: {}",
                 next->version, hover_reason);
  }
  hover_blocked_ = hover_reason;
  status_.customization_version(next->version);
  next_status_ns_ = 0;  // say so at once
  const HoverMpcConfig& c = planner_.mpc_config();
  spdlog::info("customization {} in force: horizon {:.2f} s, F_Xb in [{}, {}] N, mass {} kg, "
               "{} circles, {} boxes",
               next->version, c.horizon_s, c.fxb_min_n, c.fxb_max_n, c.params.mass_kg,
               c.circles.size(), c.boxes.size());
}

void PlannerNode::KeepAliveLoop() {
  RaiseAboveSolveLoop();
  const auto poll = std::chrono::microseconds(
      static_cast<int64_t>(std::min(5e3, 0.5e6 * settings_.keepalive_period_s)));
  // This thread wakes every few ms at a priority above the solves, so a long gap between
  // its wake-ups is the whole process frozen; the solve loop, whose solves may last their
  // budget, cannot tell.
  auto last_wake = std::chrono::steady_clock::now();
  while (!stop_.load() && !services::WaitForShutdown(poll)) {
    const auto wake = std::chrono::steady_clock::now();
    const double gap_s = std::chrono::duration<double>(wake - last_wake).count();
    last_wake = wake;
    if (settings_.rejoin_after_stall_s > 0.0 && gap_s > settings_.rejoin_after_stall_s) frozen_s_.store(gap_s);
    std::lock_guard<std::mutex> lock(shared_.mutex);
    if (shared_.keepalive.Due(NowNs())) trajectory_writer_.Publish(shared_.plan);
  }
}

void PlannerNode::PublishStatusIfDue(int64_t now_ns) {
  if (now_ns < next_status_ns_) return;
  next_status_ns_ = now_ns + static_cast<int64_t>(1e9 / settings_.status_rate_hz);
  status_.publishing(planner_.publishing());
  status_.ready(ready_);
  status_.solves(planner_.counters().solves + forward_->counters().solves);
  status_.failures(planner_.counters().failures + forward_->counters().failures);
  status_writer_.Publish(status_);
}

void PlannerNode::Handle(const PlanStep& step, int64_t now_ns, const PlannerCounters& counters) {
  const PlannerSolution& solution = step.solution;
  solve_ms_.Add(1e3 * solution.solve_time_s);
  status_.last_status(planner_.injecting() ? msg::SOLVE_STATUS_INJECTED_FAILURE
                                           : ToMsgStatus(solution.status));
  status_.last_solve_time_s(solution.solve_time_s);
  status_.last_cost(solution.cost);
  if (step.stop_keepalive()) StopKeepAlive();
  const bool ready = step.outcome == StepOutcome::kPublish && !planner_.injecting();
  if (ready != ready_) {
    ready_ = ready;
    next_status_ns_ = 0;  // say so at once
  }
  if (!planner_.injecting() && feasibility_.Solved(solution.ok(), solution.message)) {
    status_.unflyable_version(feasibility_.version());
    status_.unflyable_reason(feasibility_.reason().substr(0, 160));
    next_status_ns_ = 0;
    if (feasibility_.unflyable()) {
      spdlog::warn("customization {}: no converged solve since it was applied: {}",
                   feasibility_.version(), feasibility_.reason());
    }
  }
  if (step.outcome == StepOutcome::kFailed) {
    uint64_t held = 0;
    if (fail_log_.Allow(now_ns, &held)) {
      spdlog::warn("{}solve {} not published: {} ({}); {} failures in all ({} not logged)",
                   in_forward_flight_ ? "forward flight " : "", counters.solves,
                   ToString(solution.status), solution.message, counters.failures, held);
    }
  }
  if (step.started_publishing) {
    spdlog::info("warmed up after {} converged solves ({:.2f} ms last): publishing",
                 planner_.consecutive_ok(), 1e3 * solution.solve_time_s);
  }
  if (step.outcome != StepOutcome::kPublish) return;
  out_.t_start_ns(step.t0_ns);
  out_.cost(solution.cost);
  out_.max_violation(solution.max_violation);
  out_.solve_time_s(solution.solve_time_s);
  out_.iterations(static_cast<uint32_t>(solution.outer_iterations));
  // A forward flight plan stands for its replan period, the next solve and one retry.
  const double extra_age_s = in_forward_flight_ ? forward_->config().replan_period_s +
                                                      2.0 * forward_->config().mpc.solver.max_solve_time_s
                                                : 0.0;
  out_.kind(in_forward_flight_ ? msg::TRAJECTORY_KIND_FORWARD_FLIGHT : msg::TRAJECTORY_KIND_RECEDING_HORIZON);
  out_.stands_for_s(extra_age_s);
  std::lock_guard<std::mutex> lock(shared_.mutex);
  trajectory_writer_.Publish(out_);
  shared_.plan = out_;
  shared_.keepalive.Published(step.t0_ns, NowNs(), extra_age_s);
}

PlanStep PlannerNode::ForwardStep(const std::optional<Estimate>& estimate,
                                  const ForwardFlightCommand& command, int64_t now_ns) {
  const HoverMpcConfig bounds = ForwardCheckConfig(forward_->config().mpc);
  const RecedingHorizonPlanner::PublishCheck to_msg = [&](const PlannerSolution& s, std::string* error) {
    const PlanCheck check = CheckPlan(bounds, s.trajectory);
    if (!check.ok) {
      *error = check.reason;
      return false;
    }
    return services::ToMsg(s.trajectory, &out_, error);
  };
  forward_->SetInjectedFailure(planner_.injecting());
  const bool was_unreachable = forward_->unreachable().has_value();
  const PlanStep step = forward_->Step(estimate, command, now_ns, to_msg);
  if (!was_unreachable && forward_->unreachable() && forward_->held()) {
    spdlog::warn("forward flight to {:.2f} m/s, z {:.3f} m given up after {} failed solves: holding "
                 "{:.2f} m/s, z {:.3f} m",
                 command.velocity_mps, command.z_m, forward_->config().max_attempts,
                 forward_->held()->velocity_mps, forward_->held()->z_m);
  }
  if (step.outcome == StepOutcome::kPublish || step.outcome == StepOutcome::kFailed) {
    const ForwardFlightCommand& flown = forward_->last_command();
    spdlog::info("forward flight plan to {:.2f} m/s, z {:.3f} m: {} T {:.2f} s, {:.1f} ms, {} SQP "
                 "iterations{}",
                 flown.velocity_mps, flown.z_m, ToString(step.solution.status),
                 step.solution.trajectory.horizon_s, 1e3 * step.solution.solve_time_s,
                 step.solution.outer_iterations, step.solution.warm_started ? " (warm)" : "");
  }
  return step;
}

LoopEnd PlannerNode::Loop() {
  const int64_t silence_ns = static_cast<int64_t>(1e9 * settings_.rejoin_after_silence_s);
  const auto min_period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / settings_.max_rate_hz));
  const bool real_time = settings_.planner.real_time_iterations;
  const int64_t estimate_period_ns = static_cast<int64_t>(1e9 * settings_.estimate_period_s);
  // The solved plan as its message; a plan that leaves its bounds or enters a region
  // between breakpoints (plan_check.hpp), or that the message cannot carry, is a failed solve.
  const RecedingHorizonPlanner::PublishCheck to_msg = [this](const PlannerSolution& s,
                                                              std::string* error) {
    const PlanCheck check = CheckPlan(planner_.mpc_config(), s.trajectory);
    if (!check.ok) {
      *error = check.reason;
      return false;
    }
    return services::ToMsg(s.trajectory, &out_, error);
  };
  auto last_loop = std::chrono::steady_clock::now();
  while (!services::ShutdownRequested()) {
    const auto loop_start = std::chrono::steady_clock::now();
    const bool was_publishing = planner_.publishing();
    const double stall_s = std::chrono::duration<double>(loop_start - last_loop).count();
    if (const double frozen_s = frozen_s_.exchange(0.0); frozen_s > 0.0) {
      spdlog::warn("the process was frozen for {:.0f} ms (stopped or starved): leaving the domain "
                   "to join it again (peers may have dropped this participant)", 1e3 * frozen_s);
      return LoopEnd::kRejoin;
    }
    if (planner_.OnLoopStart(stall_s)) {
      if (was_publishing) {
        spdlog::warn("loop stalled for {:.0f} ms: warming up again before publishing",
                     std::chrono::duration<double, std::milli>(loop_start - last_loop).count());
      }
      StopKeepAlive();
    }
    last_loop = loop_start;
    if (planner_.SetInjectedFailure(g_inject_failure.load())) {
      spdlog::warn(planner_.injecting() ? "failure injection ON: every solve fails"
                                        : "failure injection OFF");
    }
    std::optional<Estimate> estimate;
    HoverTarget target;
    int64_t received_ns = 0;
    bool forward_flight = false;
    ForwardFlightCommand command;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      if (inbox_.state) estimate = Estimate{*inbox_.state, inbox_.state_time_ns};
      if (!inbox_.has_mission && estimate && !hold_target_) {
        hold_target_ = HoverTarget{estimate->x(model::kX), estimate->x(model::kZ)};
        spdlog::info("no mission yet: holding where the vehicle is, ({:.3f}, {:.3f}) m",
                     hold_target_->x_m, hold_target_->z_m);
      }
      target = inbox_.has_mission || !hold_target_ ? inbox_.target : *hold_target_;
      received_ns = inbox_.received_ns;
      forward_flight = inbox_.forward_flight;
      command = inbox_.forward_command;
    }
    ApplyCustomization(estimate);
    const int64_t now_ns = NowNs();
    if (silence_ns > 0 && received_ns > 0 && now_ns - received_ns > silence_ns) {
      spdlog::warn("no estimate for {:.2f} s: leaving the domain to join it again",
                   1e-9 * static_cast<double>(now_ns - received_ns));
      return LoopEnd::kRejoin;
    }
    PublishStatusIfDue(now_ns);
    if (!forward_flight && in_forward_flight_ && !hover_blocked_.empty()) {
      if (hover_blocked_log_.Allow(now_ns)) {
        spdlog::warn("hover mission not flown (forward flight at {:.2f} m/s goes on): {}",
                     forward_command_.velocity_mps, hover_blocked_);
      }
      forward_flight = true;
      command = forward_command_;
    }
    if (forward_flight && (command.velocity_mps != forward_command_.velocity_mps ||
                           command.z_m != forward_command_.z_m)) {
      // Under a customized condition some speeds may not be flyable: keep the last command.
      const std::string bad = forward_->config().mpc.ValidateCommand(command);
      if (!bad.empty() && in_forward_flight_) {
        if (hover_blocked_log_.Allow(now_ns)) {
          spdlog::warn("forward flight command not flown ({:.2f} m/s goes on): {}",
                       forward_command_.velocity_mps, bad);
        }
        command = forward_command_;
      }
    }
    if (forward_flight) forward_command_ = command;
    if (forward_flight != in_forward_flight_) {
      spdlog::info(forward_flight ? "entering the forward flight mode" : "leaving the forward flight mode");
      in_forward_flight_ = forward_flight;
      forward_->Leave();
    }
    const PlanStep step = forward_flight ? ForwardStep(estimate, command, now_ns)
                                         : planner_.Step(estimate, target, now_ns, to_msg);
    if (step.outcome == StepOutcome::kNoEstimate || step.outcome == StepOutcome::kStaleEstimate ||
        step.outcome == StepOutcome::kNotDue) {
      NoteOverhead(loop_start, 0.0);
      services::WaitForShutdown(std::chrono::milliseconds(2));
      continue;
    }
    Handle(step, now_ns, forward_flight ? forward_->counters() : planner_.counters());
    NoteOverhead(loop_start, step.solution.solve_time_s);
    if (step.outcome == StepOutcome::kFailed && settings_.failure_backoff_s > 0.0) {
      services::WaitForShutdown(std::chrono::nanoseconds(static_cast<int64_t>(1e9 * settings_.failure_backoff_s)));
    }
    if (real_time && !forward_flight) {
      // Between estimates: prepare the next iteration, then wait for its estimate.
      if (step.outcome == StepOutcome::kPublish || step.outcome == StepOutcome::kWarmingUp) {
        prepare_ms_.Add(1e3 * planner_.Prepare(step.t0_ns + estimate_period_ns));
      }
      WaitForEstimateAfter(step.t0_ns);
    } else {
      std::this_thread::sleep_until(loop_start + min_period);
    }
    last_loop = std::chrono::steady_clock::now();
  }
  return LoopEnd::kShutdown;
}

void PlannerNode::LogSummary() {
  const PlannerCounters& n = planner_.counters();
  spdlog::info("stopping: hover {} solves, {} failures, {} published (+{} keep-alive), {} status "
               "samples, {} skipped on stale state, {} stale results dropped, {} Lyapunov checks "
               "({} cold plans kept); solve time p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms",
               n.solves, n.failures, n.published, shared_.keepalive.republished(),
               status_writer_.published(), n.skipped_stale, n.dropped_stale, n.cold_checks,
               n.cold_kept, solve_ms_.Percentile(50), solve_ms_.Percentile(99), solve_ms_.Max());
  spdlog::info("loop time beyond the solves: p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms over {} "
               "iterations", overhead_ms_.Percentile(50), overhead_ms_.Percentile(99),
               overhead_ms_.Max(), overhead_ms_.count());
  if (settings_.planner.real_time_iterations) {
    uint64_t estimates = 0;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      estimates = inbox_.estimates;
    }
    spdlog::info("real-time iterations: {} estimates received, {} plans of one iteration of {} steps, "
                 "{} preparations (p50 {:.3f} ms, p99 {:.3f} ms)",
                 estimates, n.real_time, n.solves, n.preparations, prepare_ms_.Percentile(50),
                 prepare_ms_.Percentile(99));
  }
  const PlannerCounters& f = forward_->counters();
  if (f.solves > 0) {
    spdlog::info("forward flight (since the last customization): {} solves, {} failures, {} published",
                 f.solves, f.failures, f.published);
  }
}

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::Planner>(node.config_path);
  NodeSettings settings = FromConfig(config);
  if (g_real_time_flag) settings.planner.real_time_iterations = true;
  const HoverMpcConfig& mpc = settings.planner.mpc;
  spdlog::info("horizon {:.2f} s, {} breakpoints, order {} x {} intervals (C{}), CLF gamma {}, "
               "F_Xb in [{}, {}] N, strength {}, {}",
               mpc.horizon_s, mpc.num_breakpoints, mpc.spline.order, mpc.spline.intervals,
               mpc.spline.multiplicity - 1, mpc.clf_gamma, mpc.fxb_min_n, mpc.fxb_max_n,
               settings.ownership_strength,
               settings.planner.real_time_iterations
                   ? std::string("one real-time iteration per estimate")
                   : fmt::format("full solves, cap {:.0f} Hz", settings.max_rate_hz));
  InstallInjectionSignals();
  Carried carried;
  for (uint64_t joins = 1;; ++joins) {
    PlannerNode planner(node, settings, /*rejoining=*/joins > 1, carried);
    const LoopEnd end = planner.Loop();
    planner.LogSummary();
    if (end == LoopEnd::kShutdown) return services::kExitOk;
    carried = planner.Carry();
    spdlog::info("joining the domain again (participant {}){}", joins + 1,
                 carried.has_mission ? " with the mission in force" : "");
  }
}

}  // namespace
}  // namespace harrier::planner

int main(int argc, char** argv) {
  return harrier::services::RunNode(
      "planner", argc, argv, /*config_required=*/true,
      [](CLI::App& app) {
        app.add_flag("--real-time-iterations", harrier::planner::g_real_time_flag,
                     "one real-time iteration per estimate, whatever the config's "
                     "real_time_iterations says");
      },
      harrier::planner::Run);
}
