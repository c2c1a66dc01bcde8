#pragma once
// The planner process's policy in the forward flight mode (paper sec. 5.2): a minimum-time
// plan from the newest estimate every replan_period_s (delta = 2 s), at once when the
// operator's command changes, and again at the next estimate after a failed solve. Between
// plans the one in force flies on (its keep-alive is sent until it is older than the
// trajectory's stands_for_s allows). A failed solve leaves that plan standing (keep_plan)
// while it is retried; an injected failure does not, so that the standby takes over. Only
// converged plans that pass the publish check go out; there is no warm-up, since the mode
// is entered from hover while publishing.
//
// A new command whose solves fail max_attempts times in a row (a damaged actuator may leave
// a speed change infeasible, or beyond what the solver finds in its budget) is given up:
// the planner plans for the command of the plan in force again (holding its speed) and
// reports the command unreachable until the operator sends another.
//
// Not thread safe; never throws after construction.
#include <cstdint>
#include <optional>

#include "harrier/planner/forward_flight.hpp"
#include "harrier/planner/receding_horizon_planner.hpp"

namespace harrier::planner {

struct ForwardFlightPlannerConfig {
  ForwardFlightConfig mpc;
  double replan_period_s = 2.0;  // the paper's delta
  double max_state_age_s = 0.1;
  int max_attempts = 3;  // failed solves of a new command before it is given up

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

class ForwardFlightPlanner {
 public:
  /// epoch_ns: system-clock time of the MPC's t = 0. Throws std::invalid_argument
  /// ("ForwardFlightPlanner(): config.field = value: rule") on a bad config.
  ForwardFlightPlanner(const ForwardFlightPlannerConfig& config, int64_t epoch_ns);

  /// One step at now_ns: a solve when one is due (kNotDue otherwise).
  PlanStep Step(const std::optional<Estimate>& estimate, const ForwardFlightCommand& command,
                int64_t now_ns, const RecedingHorizonPlanner::PublishCheck& check);
  /// Leaving the mode: the next Step() solves at once, from a cold guess.
  void Leave();
  /// Injected failures (the failover tests' fault): every due solve fails.
  void SetInjectedFailure(bool on) { injecting_ = on; }

  const ForwardFlightPlannerConfig& config() const { return config_; }
  /// The command given up (see above), if any.
  const std::optional<ForwardFlightCommand>& unreachable() const { return unreachable_; }
  /// The command the last solve was for.
  const ForwardFlightCommand& last_command() const { return last_command_; }
  /// The command of the plan in force, if any.
  const std::optional<ForwardFlightCommand>& held() const { return held_; }
  const PlannerCounters& counters() const { return counters_; }
  /// The newest published plan and its start time.
  const std::optional<PlannerSolution>& last_plan() const { return last_plan_; }

 private:
  bool Due(const ForwardFlightCommand& command, int64_t now_ns) const;
  /// `command`, or the held one when `command` was given up.
  ForwardFlightCommand Effective(const ForwardFlightCommand& command) const;

  ForwardFlightPlannerConfig config_;
  ForwardFlightMpc mpc_;
  int64_t epoch_ns_;
  int64_t replan_period_ns_;
  int64_t max_state_age_ns_;
  bool injecting_ = false;
  bool retry_ = true;  // no plan yet, or the last due solve failed
  ForwardFlightCommand last_command_;
  std::optional<ForwardFlightCommand> held_;
  std::optional<ForwardFlightCommand> unreachable_;
  int attempts_ = 0;  // failed solves of last_command_ in a row
  std::optional<PlannerSolution> last_plan_;
  int64_t last_plan_t0_ns_ = 0;
  PlannerCounters counters_;
};

}  // namespace harrier::planner
