#include "planner_node.hpp"

#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "harrier/services/conversions.hpp"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/services/trajectory_conversions.hpp"
#include "planner_io.hpp"

namespace harrier::planner {

using services::NowNs;

namespace {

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

}  // namespace

void PlannerNode::LogSummary() {
  uint64_t estimates = 0;
  {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    estimates = inbox_.estimates;
  }
  LogStopping(core_, {solve_ms_, prepare_ms_, overhead_ms_, shared_.keepalive.republished(),
                      status_writer_.published(), estimates});
}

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
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    const model::Customization* in_force = inbox_.in_force ? &*inbox_.in_force : nullptr;
    const std::string bad = MissionFromMsg(m, settings_.core, in_force, &mission);
    if (!bad.empty()) {
      spdlog::warn("refused mission {}: {}", m.mission_id(), bad);
      inbox_.refused_mission_id = m.mission_id();
      inbox_.refused_mission_reason = bad;
      return;
    }
    inbox_.mission = mission;
    inbox_.mission_id = m.mission_id();
    LogMission(m.mission_id(), mission);
  };
  return cb;
}

services::ReaderCallbacks<msg::Customization> PlannerNode::CustomizationCallbacks(bool in_force) {
  services::ReaderCallbacks<msg::Customization> cb;
  cb.on_sample = [this, in_force](const msg::Customization& m, const services::ReceivedInfo&) {
    if (m.vehicle_id() != settings_.vehicle_id) return;
    model::Customization c;
    std::string error;
    const bool ok = services::FromMsg(m, &c, &error);
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    if (in_force) {
      // Another planner with other content under the number in force here: two consoles sent
      // it at once, and each planner took one. The followers take the owner's; say so.
      if (ok && inbox_.in_force && m.version() == inbox_.in_force->version &&
          m.header().source().to_string() != participant_.name() &&
          !model::SameContent(c, *inbox_.in_force)) {
        spdlog::error("customization {}: {} has other content under this number (two senders?): "
                      "the owner's is the vehicle's; send a new version", m.version(),
                      m.header().source().to_string());
      }
      const uint32_t pending = inbox_.customization ? inbox_.customization->version : 0;
      if (!ok || m.version() <= std::max(pending, inbox_.in_force_version)) return;
    }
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
  {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    inbox_.in_force_version = o.version;
    inbox_.in_force = core_.in_force();
  }
  // What is in force, with its content, for whoever joins later.
  msg::Customization m;
  std::string error;
  if (services::ToMsg(*core_.in_force(), &m, &error)) {
    m.vehicle_id(settings_.vehicle_id);
    in_force_writer_.Publish(m);
  } else {
    spdlog::error("customization {} in force but not publishable on {}: {}", o.version,
                  services::topics::kCustomizationInForce, error);
  }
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

// The missions in force and refused on the status, at once when they changed.
void PlannerNode::AnswerMission(const Inbox& inbox) {
  if (inbox.mission_id == status_.mission_id() && inbox.refused_mission_id == status_.refused_mission_id()) {
    return;
  }
  status_.mission_id(inbox.mission_id);
  status_.refused_mission_id(inbox.refused_mission_id);
  status_.refused_mission_reason(inbox.refused_mission_reason.substr(0, 160));
  next_status_ns_ = 0;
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
    if (core_.SetInjectedFailure(inject_failure_.load())) {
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
      AnswerMission(inbox_);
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

}  // namespace harrier::planner
