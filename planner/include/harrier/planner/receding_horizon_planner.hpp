#pragma once
// The planner process's policy around the hover MPC (paper sec. 5.3 and Fig. 7): solve from
// the newest estimate, again as soon as done, and decide what may be published.
//
//   - A solve needs an estimate younger than max_state_age_s.
//   - The initial input of solve i is tied to the previous plan's input at t_i (the MPC's
//     tie_initial_input), to limit jumps between successive trajectories.
//   - Only converged solves are published, and only after warmup_solves converged solves in
//     a row: at start, and after the loop itself stalled for longer than
//     rewarm_after_stall_s (the process was stopped or starved). A resumed or restarted
//     planner so never takes ownership before it is current. A failed solve publishes
//     nothing (the trajectory deadline hands the vehicle to the standby); a planner that
//     was publishing publishes its next converged solve.
//   - A converged result that arrives older than max_state_age_s + max_result_delay_s (the
//     process was stopped mid-solve) starts in the past: it is dropped, not counted as a
//     failure, and warm-up starts again.
//   - Injected failures (the failover tests' fault) make every solve fail.
//
// Alongside, KeepAlive decides when the newest plan is sent again while a long solve runs,
// so that a healthy owner keeps the 50 ms trajectory deadline, and when it is too old to.
//
// Not thread safe; never throws after construction.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "harrier/model/types.hpp"
#include "harrier/planner/hover_mpc.hpp"
#include "harrier/planner/plan_gate.hpp"

namespace harrier::planner {

struct RecedingHorizonConfig {
  HoverMpcConfig mpc;
  int warmup_solves = 3;  // 0: publish from the first converged solve
  double max_state_age_s = 0.1;
  double max_result_delay_s = 0.25;  // the paper's slowest delta_c(i)
  double rewarm_after_stall_s = 0.5;
  // One real-time iteration per estimate (HoverMpc::SolveRealTime) in place of a full
  // solve, with Prepare() between estimates; warm-up, publication and failures as for
  // full solves. A real-time plan that the publish check refuses (one iteration meets the
  // rows only to first order) is replaced by a full solve of the same estimate.
  bool real_time_iterations = false;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

/// The newest state estimate: x at sample_time_ns (system clock).
struct Estimate {
  model::StateVector x;
  int64_t sample_time_ns = 0;
};

/// What one step of the loop did.
enum class StepOutcome {
  kNoEstimate,     // nothing to solve from yet
  kStaleEstimate,  // the newest estimate is older than max_state_age_s: not solved
  kPublish,        // converged and warmed up: publish solution
  kWarmingUp,      // converged, not yet warmed up
  kFailed,         // not converged, injected failure, or refused by the publish check
  kDroppedStale,   // converged, but the result arrived too late
  kNotDue,         // forward flight: the plan in force stands until the replan period ends
};

struct PlanStep {
  StepOutcome outcome = StepOutcome::kNoEstimate;
  PlannerSolution solution;        // when a solve ran
  int64_t t0_ns = 0;               // the estimate's time = trajectory time 0
  bool started_publishing = false;  // warm-up completed on this step
  // A failed forward flight solve: the plan in force still stands (it is feasible and flies
  // on steadily) while the solve is retried.
  bool keep_plan = false;

  /// The last published plan must not be sent again.
  bool stop_keepalive() const {
    return !keep_plan && (outcome == StepOutcome::kFailed || outcome == StepOutcome::kDroppedStale);
  }
};

struct PlannerCounters {
  uint64_t solves = 0;
  uint64_t failures = 0;
  uint64_t published = 0;
  uint64_t skipped_stale = 0;  // steps with only a stale estimate
  uint64_t dropped_stale = 0;  // converged results that arrived too late
  uint64_t cold_checks = 0;
  uint64_t cold_kept = 0;
  uint64_t real_time = 0;     // plans of one real-time iteration (the others full solves)
  uint64_t preparations = 0;  // real-time iterations prepared
};

class RecedingHorizonPlanner {
 public:
  /// The system clock [ns]; a result's age is measured with it after the solve.
  using Clock = std::function<int64_t()>;
  using PublishCheck = planner::PublishCheck;  // plan_gate.hpp

  /// epoch_ns: system-clock time of the MPC's t = 0. Throws std::invalid_argument
  /// ("RecedingHorizonPlanner(): config.field = value: rule") on a bad config.
  RecedingHorizonPlanner(const RecedingHorizonConfig& config, int64_t epoch_ns, Clock clock);

  /// The loop starts again `since_last_s` after its previous iteration ended. True when that
  /// was a stall long enough to warm up again (the caller stops its keep-alive).
  bool OnLoopStart(double since_last_s);

  /// Injected failures on or off; true when that changed.
  bool SetInjectedFailure(bool on);

  /// One solve from `estimate` toward `target`, now_ns being the time the step started.
  PlanStep Step(const std::optional<Estimate>& estimate, const HoverTarget& target,
                int64_t now_ns, const PublishCheck& check);

  /// Real-time iterations: the preparation for the estimate expected at next_t0_ns (after
  /// a converged step). Returns its time [s], 0 when nothing was prepared.
  double Prepare(int64_t next_t0_ns);

  /// Replaces the MPC's problem between solves (an online customization). The next solve
  /// starts cold; publishing and the warm-up count carry on. Empty on success, else the
  /// reason the config was refused, and the previous problem stays in force.
  std::string Reconfigure(const HoverMpcConfig& config);
  const HoverMpcConfig& mpc_config() const { return config_.mpc; }

  bool publishing() const { return publishing_; }
  bool injecting() const { return injecting_; }
  /// Converged solves in a row (the warm-up count).
  uint64_t consecutive_ok() const { return consecutive_ok_; }
  const PlannerCounters& counters() const { return counters_; }
  /// The newest converged plan (the input tie's source) and its start time.
  const std::optional<PlannerSolution>& last_plan() const { return last_plan_; }

 private:
  /// The previous plan's input at t0_ns, or the hover input without one.
  model::InputVector PreviousInput(int64_t t0_ns) const;
  void StopPublishing();

  RecedingHorizonConfig config_;
  HoverMpc mpc_;
  int64_t epoch_ns_;
  Clock clock_;
  model::InputVector hover_input_;
  int64_t max_state_age_ns_;
  int64_t max_result_age_ns_;
  bool publishing_ = false;
  bool injecting_ = false;
  uint64_t consecutive_ok_ = 0;
  std::optional<PlannerSolution> last_plan_;
  int64_t last_plan_t0_ns_ = 0;
  PlannerCounters counters_;
};

/// When to send the newest plan again (every period_s while the solver works) and when it
/// is too old to (older than max_plan_age_s: the solver is stuck; let the deadline hand
/// ownership over). Timing only: the caller holds the plan and serialises the calls.
class KeepAlive {
 public:
  KeepAlive(double period_s = 0.020, double max_plan_age_s = 0.250);

  /// A plan starting at plan_t0_ns was published at now_ns; it may be sent again until it
  /// is extra_age_s older than max_plan_age_s (a forward flight plan: its replan period).
  void Published(int64_t plan_t0_ns, int64_t now_ns, double extra_age_s = 0.0);
  /// Nothing may be sent again until the next Published().
  void Stop() { valid_ = false; }
  /// At now_ns: true when the plan is due again (the caller sends it; counted). A plan past
  /// its age stops the keep-alive.
  bool Due(int64_t now_ns);

  bool active() const { return valid_; }
  uint64_t republished() const { return republished_; }

 private:
  int64_t period_ns_;
  int64_t max_plan_age_ns_;
  bool valid_ = false;
  int64_t plan_t0_ns_ = 0;
  int64_t last_publish_ns_ = 0;
  int64_t extra_age_ns_ = 0;
  uint64_t republished_ = 0;
};

}  // namespace harrier::planner
