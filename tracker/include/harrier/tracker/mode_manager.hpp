#pragma once
// The tracker's choice of reference and its mode machine.
//
//   TRAJECTORY  the owning planner's newest trajectory, evaluated at wall-clock time (the
//               part that elapsed while it was computed and sent is skipped, paper sec. 5.3
//               and Fig. 7). A forward flight plan (sec. 5.2) flies on in steady flight past
//               its horizon (x grows at x'(T), the rest held) until the next plan, and its
//               samples are accepted up to its stands_for_s older than a hover plan's.
//   HOVER       the hover LQR at the mission target: before any trajectory, and whenever
//               the trajectory is stale (no sample within trajectory_timeout), past its
//               horizon, or evaluates to non-finite values. The reference is the target
//               moved to within hover_max_position_error_m of the vehicle (per axis), so
//               that a far target is approached at hover attitude instead of at what a
//               6 m error asks of the LQR (the pitch went past 140 deg). Before any target
//               is set the vehicle holds where the first estimate puts it. Out of forward flight the hover
//               target becomes where the vehicle is, at the plan's altitude: the mission's
//               target may lie far behind.
//   WATCHDOG    the state estimates stopped (no estimate within state_timeout, a stall of
//               the tracker's own loop credited, model::SilenceTimeout): control is
//               released to io_bridge's hover hold (the first rung of the timeout ladder,
//               io_bridge_config.proto)
//
// An estimate always leaves WATCHDOG, to TRAJECTORY or HOVER. The class is not thread safe:
// the process serialises its calls. Never throws after construction.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/silence_timeout.hpp"
#include "harrier/model/spline_trajectory.hpp"
#include "harrier/model/types.hpp"
#include "harrier/tracker/controller.hpp"

namespace harrier::tracker {

enum class Mode { kHover, kTrajectory, kWatchdog };
const char* ToString(Mode mode);

struct ModeManagerConfig {
  double trajectory_timeout_s = 0.25;  // a trajectory older than this is dropped
  // A sample whose plan started longer than this before it arrived is refused: a plan
  // held back in a writer while its planner was cut off (a link, a hang) is delivered
  // late, and flying its tail would be flying old information. Covers a solve, the
  // planner's keep-alive (0.25 s) and the clock offset between hosts.
  double max_plan_age_s = 0.5;
  double state_timeout_s = 0.05;       // no estimate for this long: watchdog
  // The watchdog loop runs every 5 ms; a wake-up more than this late is a stall of the
  // tracker itself and is credited to the state timeout.
  double watchdog_late_after_s = 0.010;
  // The hover reference's largest distance from the vehicle, per axis [m] (inf: none).
  double hover_max_position_error_m = std::numeric_limits<double>::infinity();

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

/// A trajectory sample of the owning writer, as received.
struct TrajectorySample {
  model::SplineTrajectory spline;
  int64_t t_start_ns = 0;   // trajectory time 0 on the system clock
  int64_t received_ns = 0;
  std::string source;       // the planner that wrote it
  uint64_t seq = 0;
  bool forward_flight = false;   // flown on in steady flight past its horizon
  double stands_for_s = 0.0;     // forward flight: the next plan comes within this long of the start
};

/// A change of mode, for the log.
struct ModeChange {
  Mode from;
  Mode to;
  const char* why;
};

/// What the tracker should do with one state estimate.
struct ReferenceChoice {
  Reference reference;
  bool from_trajectory = false;
  std::string trajectory_source;  // when from_trajectory
  uint64_t trajectory_seq = 0;
  std::optional<ModeChange> change;
};

/// A new trajectory sample took effect; `owner_changed` with the previous owner's name and
/// how long its last sample was before this one.
struct TrajectoryUpdate {
  bool refused = false;      // too old (max_plan_age_s): the trajectory in use is kept
  double plan_age_ms = 0.0;  // received minus plan start
  bool first = false;
  bool owner_changed = false;
  std::string previous_source;
  double since_previous_ms = 0.0;
};

class ModeManager {
 public:
  /// Throws std::invalid_argument("ModeManager(): config.field = value: rule").
  ModeManager(const model::DuctedFanParams& params, const ModeManagerConfig& config);

  /// Mission target of the hover fallback (world frame, z down) [m]. Until the first call,
  /// the position of the first estimate.
  void SetHoverTarget(double x_m, double z_m);
  bool has_target() const { return has_target_; }
  /// The model the trajectory's inputs are evaluated with (an online customization).
  void SetModel(const model::DuctedFanParams& params) { params_ = params; }
  double target_x_m() const { return target_x_m_; }
  double target_z_m() const { return target_z_m_; }

  /// The owning writer's newest sample replaces the trajectory in use.
  TrajectoryUpdate OnTrajectory(TrajectorySample sample);

  /// A state estimate received at receive_ns, to be used at now_ns: the reference to track
  /// and the mode change it causes, if any.
  /// x_hat: the estimate (for the hover target after forward flight; may be null).
  ReferenceChoice OnState(int64_t receive_ns, int64_t now_ns, const TwoDofController& controller,
                          const model::StateVector* x_hat = nullptr);

  /// A wake-up of the watchdog loop at now_ns. True when a release is due (the mode is then
  /// WATCHDOG; the change, if any, in *change).
  bool OnWatchdogTick(int64_t now_ns, std::optional<ModeChange>* change);

  Mode mode() const { return mode_; }
  uint64_t owner_changes() const { return owner_changes_; }

 private:
  /// The trajectory reference at now_ns, or nullopt with *why_not set.
  std::optional<Reference> TrajectoryReference(int64_t now_ns, const char** why_not) const;
  std::optional<ModeChange> SetMode(Mode next, const char* why);

  model::DuctedFanParams params_;
  int64_t trajectory_timeout_ns_;
  int64_t max_plan_age_ns_;
  int64_t watchdog_late_after_ns_;
  model::SilenceTimeout state_silence_;
  double target_x_m_ = 0.0;
  double target_z_m_ = 0.0;
  bool has_target_ = false;
  double hover_max_error_m_;
  std::optional<TrajectorySample> trajectory_;
  int64_t last_state_rx_ns_ = 0;  // 0: no estimate yet
  int64_t last_wake_ns_ = 0;      // the watchdog loop's previous wake-up (0: none)
  Mode mode_ = Mode::kHover;
  bool announced_ = false;  // the first mode is reported once
  uint64_t owner_changes_ = 0;
};

}  // namespace harrier::tracker
