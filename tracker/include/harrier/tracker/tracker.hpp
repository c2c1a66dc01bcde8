#pragma once
// The tracker node's policy without DDS: the 2-DOF control law (paper Fig. 1) with its
// mode machine, altitude integral, arming gate and the customization in force. The tracker
// process converts samples and publishes what this returns; the in-process loops fly the
// same object.
//
//   OnEstimate      one state estimate -> the command for the plant: the owning planner's
//                   trajectory at now (mode_manager.hpp), the gain schedule and inner theta
//                   loop (controller.hpp), plus the altitude integral, which restarts from
//                   zero on every mode change. Nothing before the arming gate opens
//                   (arming_gate.hpp).
//   OnWatchdogTick  every 5 ms: while estimates are missing, a release (mode WATCHDOG) that
//                   hands the plant to io_bridge's hover hold.
//   OnCustomization a new version's condition (model, input bounds) rebuilds the law: the
//                   gains for the new model and the saturation at the tighter of the
//                   configured limits and the new bounds. A version that changes only the
//                   mission or the environment keeps the law (rebuilding its gain grid takes
//                   ~15 ms, three control periods). A version that is invalid, or for which
//                   no law can be built, is refused and the previous law stays.
//
// Times are nanoseconds on the system clock (trajectories are stamped on it). Not thread
// safe: the process serialises its calls. Never throws after construction.
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "harrier/model/arena.hpp"
#include "harrier/model/customization.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"
#include "harrier/tracker/altitude_integrator.hpp"
#include "harrier/tracker/arming_gate.hpp"
#include "harrier/tracker/controller.hpp"
#include "harrier/tracker/mode_manager.hpp"

namespace harrier::tracker {

struct TrackerNodeConfig {
  model::DuctedFanParams params;
  TrackerConfig law;
  ModeManagerConfig modes;
  AltitudeIntegratorConfig integral;
  ArmingGateConfig arming;
  // The hover target until a mission sets one (world frame, z down) [m]; none: where the
  // first estimate puts the vehicle.
  std::optional<double> target_x_m, target_z_m;
  // Where a mission may send the vehicle (the planners hold the same extent).
  model::Arena arena;
  // Customizations take effect here as the planners decide (model::VersionFollower): the
  // version the owning planner reports in force. false: each one is validated and applied
  // here alone (a stack without planners).
  bool customization_from_planners = true;
};

/// The configured law with a customization's condition: its model, and its input bounds
/// within the configured actuator limits. Throws std::invalid_argument or
/// std::runtime_error when no law can be built (the vehicle cannot hover, a gain point is
/// not stable).
std::unique_ptr<TwoDofController> CustomizedController(const model::DuctedFanParams& params,
                                                       const TrackerConfig& base,
                                                       const model::Customization& c);

/// What the tracker sends the plant.
struct PlantCommand {
  model::InputVector u = model::InputVector::Zero();
  Mode mode = Mode::kHover;
  bool release = false;  // a watchdog release: io_bridge flies its hover hold
  // The reference flown (NaN in a release).
  model::StateVector x_d = model::StateVector::Constant(std::nan(""));
  model::InputVector u_d = model::InputVector::Constant(std::nan(""));
  // The trajectory flown (a release: that of the last command); empty: none.
  std::string trajectory_source;
  uint64_t trajectory_seq = 0;
  // The measurement the estimate was made from (a release: that of the last command), so
  // io_bridge can tell which command a release supersedes.
  int64_t measurement_stamp_ns = 0;
  std::optional<ModeChange> change;  // the mode change this command made
  bool first = false;                // the first command since the gate opened
};

/// A state estimate as the tracker receives it.
struct EstimateSample {
  model::StateVector x_hat;
  int64_t sample_time_ns = 0;        // the estimate's own time (the integral's step)
  int64_t measurement_stamp_ns = 0;  // of the measurement it fused last
};

/// What became of a customization.
struct CustomizationOutcome {
  enum class Kind {
    kSame,     // the version in force: nothing to do
    kKept,     // mission or environment only: in force, the law kept
    kRebuilt,  // in force, the law rebuilt for its condition
    kRefused,  // not in force; `reason` says why, the previous version stays
  };
  Kind kind = Kind::kSame;
  uint32_t version = 0;
  uint32_t in_force = 0;  // the version in force afterwards
  std::string reason;
  double rebuild_ms = 0.0;
};

struct TrackerStats {
  uint64_t commands = 0;           // from estimates
  uint64_t releases = 0;           // watchdog releases
  uint64_t trajectories_refused = 0;
  uint64_t owner_changes = 0;
  double integral_force_n = 0.0;
  uint64_t integral_held_at_limit = 0;
};

class Tracker {
 public:
  /// Throws std::invalid_argument on a bad config, std::runtime_error on a failed CARE.
  explicit Tracker(const TrackerNodeConfig& config);

  /// A mission's hover target; the reason (nothing changed) when it lies outside the arena
  /// (or is not finite), else "".
  std::string SetHoverTarget(double x_m, double z_m);
  /// The owning planner's sample (see ModeManager::OnTrajectory); a refused one is counted.
  TrajectoryUpdate OnTrajectory(TrajectorySample sample);
  /// A trajectory that could not be converted: counted as refused.
  void OnTrajectoryRefused() { ++stats_.trajectories_refused; }
  /// A planner's status: its readiness (the arming gate) and, with
  /// customization_from_planners, its version in force, which may put that version in
  /// force here (the outcome, when it did or could not).
  std::optional<CustomizationOutcome> OnPlannerStatus(const model::PlannerReport& report,
                                                      bool ready);
  /// A customization received, or the reason it could not be converted (`c.version` set
  /// either way). With customization_from_planners it is a planner's version in force
  /// (customization_in_force), held until the owning planner reports it in force; else the
  /// operator's, validated and applied at once, versions only increasing
  /// (model::CheckVersion). Nothing when there is nothing to say.
  std::optional<CustomizationOutcome> OnCustomizationReceived(const model::Customization& c,
                                                              const std::string& conversion_error,
                                                              int64_t now_ns,
                                                              const std::string& source = "");
  /// Puts `c` in force if the law can be built for it (the step both paths above end in).
  CustomizationOutcome OnCustomization(const model::Customization& c,
                                       const std::string& conversion_error = {});

  /// The command for an estimate received at receive_ns, to be applied at now_ns; nothing
  /// before the arming gate opens.
  std::optional<PlantCommand> OnEstimate(const EstimateSample& estimate, int64_t receive_ns,
                                         int64_t now_ns);
  /// A wake-up of the watchdog at now_ns: a release when one is due.
  std::optional<PlantCommand> OnWatchdogTick(int64_t now_ns);

  /// Whether the arming gate is open at now_ns, and why not ("" once open).
  bool Armed(int64_t now_ns) { return arming_.Armed(now_ns); }
  std::string WaitingFor(int64_t now_ns) const { return arming_.WaitingFor(now_ns); }
  std::vector<std::string> ReadyPlanners(int64_t now_ns) const { return arming_.Ready(now_ns); }

  Mode mode() const { return modes_.mode(); }
  double target_x_m() const { return modes_.target_x_m(); }
  double target_z_m() const { return modes_.target_z_m(); }
  const TwoDofController& controller() const { return *controller_; }
  /// The customization in force (version 0: none).
  const model::Customization& customization() const { return in_force_; }
  const TrackerNodeConfig& config() const { return config_; }
  TrackerStats stats() const;

 private:
  TrackerNodeConfig config_;
  std::unique_ptr<TwoDofController> controller_;
  ModeManager modes_;
  ArmingGate arming_;
  AltitudeIntegrator integral_;
  model::InputVector release_input_;
  std::optional<CustomizationOutcome> AdoptDue(int64_t now_ns);

  model::Customization in_force_;
  model::VersionFollower follower_;
  model::StateVector last_x_hat_ = model::StateVector::Constant(std::nan(""));
  int64_t last_sample_ns_ = 0;  // of the last estimate (0: none), for the integral's step
  int64_t last_measurement_stamp_ns_ = 0;
  std::string last_trajectory_source_;
  uint64_t last_trajectory_seq_ = 0;
  bool commanded_ = false;
  TrackerStats stats_;
};

}  // namespace harrier::tracker
