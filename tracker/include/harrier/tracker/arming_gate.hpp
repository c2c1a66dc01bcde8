#pragma once
// When the tracker may first command the plant (io_bridge holds the vehicle on its stand
// until its first command): with min_ready_planners = 0 at once; otherwise once that many
// planners report ready in their status (warmed up, their last solve converged) and the
// owning planner's trajectory has arrived. So the primary and the hot standby both hold a
// converged plan before any fault can need one, and the maneuver is flown by a plan from
// its first command, never by the hover fallback. Once armed it stays armed: a planner
// failing later is what failover is for.
//
// Times are nanoseconds on one clock; not thread safe; never throws after construction.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace harrier::tracker {

struct ArmingGateConfig {
  int min_ready_planners = 0;
  // A status older than this does not count [s] (planners publish at 10 Hz).
  double status_timeout_s = 0.5;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

class ArmingGate {
 public:
  /// Throws std::invalid_argument("ArmingGate(): config.field = value: rule").
  explicit ArmingGate(const ArmingGateConfig& config);

  /// A planner's status: whether it reports ready.
  void OnPlannerStatus(const std::string& planner_id, bool ready, int64_t now_ns);
  /// A trajectory of the owning planner arrived.
  void OnTrajectory() { trajectory_ = true; }

  /// Whether the plant may be commanded at now_ns; true from the first time it may on.
  bool Armed(int64_t now_ns);
  /// The planners ready at now_ns, by name.
  std::vector<std::string> Ready(int64_t now_ns) const;
  /// Why not armed yet, for the log ("" once armed).
  std::string WaitingFor(int64_t now_ns) const;

 private:
  struct Heard {
    bool ready = false;
    int64_t at_ns = 0;
  };
  ArmingGateConfig config_;
  int64_t status_timeout_ns_;
  std::map<std::string, Heard> planners_;
  bool trajectory_ = false;
  bool armed_ = false;
};

}  // namespace harrier::tracker
