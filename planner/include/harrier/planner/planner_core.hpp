#pragma once
// The planner node's policy without DDS: the hover planner (receding_horizon_planner.hpp)
// and the forward flight planner (forward_flight_planner.hpp), which of them flies
// (ModeSelector), the customization in force and whether it still admits a plan
// (feasibility_watch.hpp). The planner process feeds it the newest estimate, mission and
// customization, publishes what a step returns and logs its events; the in-process loops
// can fly the same object.
//
//   Step            one iteration: the mode the mission asks for (ModeSelector), the hold
//                   target before any mission (where the vehicle was first seen), then a
//                   solve of that mode's planner. Every plan passes CheckPlan against the
//                   bounds of its own problem (between breakpoints too) before the caller's
//                   serializer sees it; a refusal is a failed solve.
//   OnCustomization between two solves: the version is validated against the start-up
//                   configuration and the vehicle's position, and applied to both planners;
//                   in hover the hover problem must accept it, in forward flight a
//                   condition that leaves no hover (F_Xb^max at or below m g_eff) applies to
//                   forward flight alone and hover stays unavailable until a version allows
//                   it again. A refused version leaves the previous one in force.
//
// Not thread safe; never throws after construction.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "harrier/model/arena.hpp"
#include "harrier/model/customization.hpp"
#include "harrier/planner/feasibility_watch.hpp"
#include "harrier/planner/forward_flight_planner.hpp"
#include "harrier/planner/receding_horizon_planner.hpp"

namespace harrier::planner {

/// The forward flight problem under a customization's condition: its model and bounds.
ForwardFlightPlannerConfig CustomizedForward(const ForwardFlightPlannerConfig& base,
                                             const model::Customization& c);

/// The mission as the node holds it.
struct MissionInput {
  bool has_mission = false;  // none yet: the vehicle holds where it was first seen
  HoverTarget target;
  bool forward_flight = false;
  ForwardFlightCommand command;
};

/// Hover or forward flight. The mission's mode, except: out of forward flight while hover is
/// unavailable under the customization in force, forward flight goes on at its last
/// command; and a forward flight command that the forward problem refuses (a damaged
/// actuator leaves only some speeds flyable) is not flown: the last command goes on, or
/// hover when forward flight has not begun (PlannerCore then flies the hover target in
/// force, not the forward mission's).
class ModeSelector {
 public:
  struct Choice {
    bool forward_flight = false;
    ForwardFlightCommand command;
    bool changed = false;  // the mode changed (the forward planner starts cold)
    // Why the mission's request is not flown as asked (empty: it is).
    std::string hover_refused;    // hover asked, hover unavailable: this reason
    std::string command_refused;  // a forward command refused: the forward problem's reason
  };
  /// `validate`: the forward problem's verdict on a command (empty: flyable).
  Choice Select(const MissionInput& mission, const std::string& hover_unavailable,
                const std::function<std::string(const ForwardFlightCommand&)>& validate);

  bool forward_flight() const { return forward_flight_; }
  /// Back to hover until the mission asks for forward flight again and `validate` lets it
  /// (a command given up with no forward plan in force).
  void LeaveForwardFlight() { forward_flight_ = false; }
  /// The forward command last flown.
  const ForwardFlightCommand& command() const { return command_; }

 private:
  bool forward_flight_ = false;
  ForwardFlightCommand command_;
};

struct PlannerCoreConfig {
  RecedingHorizonConfig hover;
  ForwardFlightPlannerConfig forward;
  model::Arena arena;  // where a mission may send the vehicle
};

/// Empty when `mission` may be flown: its hover target inside the arena and, in forward
/// flight, no keep-out region or altitude limit in force (`in_force`, may be null: forward
/// flight does not enforce them) and a command the forward problem takes at an altitude
/// inside the arena. Else the reason.
std::string CheckMission(const PlannerCoreConfig& config, const MissionInput& mission,
                         const model::Customization* in_force = nullptr);

/// Why forward flight cannot fly under `c` (its keep-out regions or altitude limits, which
/// only the hover problem enforces), or "". A customization with them is refused in forward
/// flight, and a forward command waits in hover while they are in force.
std::string ForwardFlightRefuses(const model::Customization& c);

/// What became of a customization.
struct PlannerCustomizationOutcome {
  enum class Kind { kSame, kApplied, kRefused };
  Kind kind = Kind::kSame;
  uint32_t version = 0;
  std::string reason;             // kRefused: why
  std::string hover_unavailable;  // kApplied in forward flight: why hover is not, under it
};

/// One iteration of the planner loop.
struct CoreStep {
  PlanStep step;                // the solve, if one ran (kNoEstimate / kNotDue: none)
  ModeSelector::Choice mode;    // which planner stepped, and why the mission was not flown as asked
  std::optional<HoverTarget> hold_target_set;  // the hold target was set on this step
  bool forward_given_up = false;  // a forward command was given up on this step
  // A forward command was given up with no forward plan in force (max_attempts failed
  // solves from hover): back to hover, and refused until another command comes.
  bool forward_abandoned = false;
  bool ready_changed = false;     // ready() changed on this step
  bool feasibility_changed = false;  // feasibility().unflyable() changed on this step
  // A published plan stands for this long past the usual keep-alive age (forward flight:
  // its replan period, the next solve and one retry) [s].
  double stands_for_s = 0.0;
};

class PlannerCore {
 public:
  using Clock = RecedingHorizonPlanner::Clock;
  /// Converts a checked plan into the process's message; false with *error counts as a
  /// failed solve.
  using Serializer = RecedingHorizonPlanner::PublishCheck;

  /// epoch_ns: the system-clock time of the MPCs' t = 0. Throws std::invalid_argument on a
  /// bad config.
  PlannerCore(const PlannerCoreConfig& config, int64_t epoch_ns, Clock clock);

  /// The loop starts again since_last_s after its previous iteration ended: true when that
  /// stall makes the planner warm up again (the caller stops its keep-alive).
  bool OnLoopStart(double since_last_s) { return hover_.OnLoopStart(since_last_s); }
  /// Injected failures (the failover tests' fault) on or off; true when that changed.
  bool SetInjectedFailure(bool on);

  /// Between two solves, with the newest estimate (a keep-out region must not contain the
  /// vehicle).
  PlannerCustomizationOutcome OnCustomization(const model::Customization& c, const Estimate& estimate);

  /// One iteration at now_ns.
  CoreStep Step(const std::optional<Estimate>& estimate, const MissionInput& mission, int64_t now_ns,
                const Serializer& serialize);
  /// Real-time iterations (hover): the preparation for the estimate expected at next_t0_ns.
  double Prepare(int64_t next_t0_ns) { return hover_.Prepare(next_t0_ns); }

  bool publishing() const { return hover_.publishing(); }
  bool injecting() const { return hover_.injecting(); }
  /// The last step published its plan (planner_status.ready).
  bool ready() const { return ready_; }
  bool forward_flight() const { return mode_.forward_flight(); }
  /// Solves and failures of both planners.
  uint64_t solves() const { return hover_.counters().solves + forward_->counters().solves; }
  uint64_t failures() const { return hover_.counters().failures + forward_->counters().failures; }
  /// The counters of the planner that flies now.
  const PlannerCounters& counters() const {
    return forward_flight() ? forward_->counters() : hover_.counters();
  }
  const PlannerCoreConfig& config() const { return config_; }
  const RecedingHorizonPlanner& hover() const { return hover_; }
  const ForwardFlightPlanner& forward() const { return *forward_; }
  const FeasibilityWatch& feasibility() const { return feasibility_; }
  /// The customization applied last (none: as configured).
  const std::optional<model::Customization>& in_force() const { return in_force_; }
  uint32_t customization_version() const { return in_force_ ? in_force_->version : 0; }
  /// Why hover is not available under the version in force (empty: it is).
  const std::string& hover_unavailable() const { return hover_unavailable_; }

 private:
  PlannerCoreConfig config_;
  Clock clock_;
  RecedingHorizonPlanner hover_;
  std::unique_ptr<ForwardFlightPlanner> forward_;  // replaced by a customization
  ModeSelector mode_;
  FeasibilityWatch feasibility_;
  std::optional<model::Customization> in_force_;
  std::string hover_unavailable_;
  std::optional<ForwardFlightCommand> abandoned_;  // refused until another command comes
  int entry_failures_ = 0;  // failed forward solves with no forward plan in force
  std::optional<HoverTarget> hover_target_;  // the hover target in force (none: not yet known)
  bool ready_ = false;
};

}  // namespace harrier::planner
