#pragma once
// Reading and judging the launcher's traces (harrier_launch --trace PREFIX: PREFIXtruth.csv,
// PREFIXcommand.csv, PREFIXtrajectory.csv), apart from any process or DDS, so that every
// figure the launcher, a campaign or the scenario runner reports comes from one tested place.
//
//   truth.csv       t_s, the plant state (x, z, theta, x', z', theta'), the applied forces,
//                   armed, safe_command, the tracker's mode, the trajectory's source, and the
//                   plant guard (PLANT_GUARD_*: 0 held, 1 command, 2 hover hold, 3 safe)
//   command.csv     t_rx_s, mode (0 hover, 1 trajectory, 2 watchdog), trajectory_source, ...
//   trajectory.csv  t_rx_s, t_start_s, source, seq, ... of each trajectory of the owning
//                   planner (the launcher reads the topic with exclusive ownership, as the
//                   tracker does)
//
// Times are the traces' own axis [s]. Functions never throw on a trace's content; a file
// that cannot be read gives an empty trace.
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace harrier::analysis {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

/// io_bridge's plant guard, as truth.csv writes it (measurement.idl, PlantGuard).
enum class Guard { kHeld = 0, kCommand = 1, kHold = 2, kSafe = 3, kUnknown = -1 };

struct TruthRow {
  double t_s = 0.0;
  std::array<double, 6> q{};  // (x, z, theta, x', z', theta')
  double f_xb_n = 0.0, f_zb_n = 0.0;
  bool armed = false;
  Guard guard = Guard::kUnknown;
};

struct CommandRow {
  double t_s = 0.0;
  int mode = 0;        // command.idl ControlMode: 0 hover, 1 trajectory, 2 watchdog
  std::string source;  // the trajectory's planner ("" in hover)
};

struct TrajectoryRow {
  double t_s = 0.0;        // received
  double t_start_s = 0.0;  // the plan's start
  std::string source;      // the planner that sent it
};

/// The armed rows of a truth trace, in order.
std::vector<TruthRow> ReadTruth(const std::string& path);
std::vector<CommandRow> ReadCommands(const std::string& path);
std::vector<TrajectoryRow> ReadTrajectories(const std::string& path);

/// A change of the trajectory's owner in the commands flown: the first command from `to`'s
/// plan after commands from `from`'s (hover commands in between, which name no plan, are
/// neither).
struct OwnerChange {
  double t_s = 0.0;
  std::string from, to;
};
/// Every owner change at or after since_s (the owner before since_s counts as the previous
/// one).
std::vector<OwnerChange> OwnerChanges(const std::vector<CommandRow>& commands,
                                      double since_s = -std::numeric_limits<double>::infinity());

/// A change of the owner in the trajectories received, with the gap the tracker saw: from
/// the old owner's last sample to the new owner's first [ms].
struct OwnerSwitch {
  double t_s = 0.0;  // the new owner's first sample
  std::string from, to;
  double gap_ms = 0.0;
};
std::vector<OwnerSwitch> OwnerSwitches(const std::vector<TrajectoryRow>& trajectories);

/// When the commands left `mode` (command.idl ControlMode): the first command in another
/// mode after one in `mode`, with the mode it went to.
struct ModeExit {
  double t_s = 0.0;
  int to = 0;
};
std::vector<ModeExit> ModeExits(const std::vector<CommandRow>& commands, int mode);

/// Time of the first armed sample (the plant went live), NaN when none.
double LiveTime(const std::vector<TruthRow>& truth);

/// How far the vehicle went from where it was at t_from, over [t_from, t_to].
struct Excursion {
  double x0_m = kNan, z0_m = kNan;  // at t_from
  double max_dx_m = 0.0, max_dz_m = 0.0;
  double max_pitch_deg = 0.0;       // |theta - 90 deg| at most, wrapped
  double pitch_at_start_deg = kNan;
  double speed_at_start_mps = kNan;  // |x'| at t_from
  double z_min_m = kNan, z_max_m = kNan;
  int samples = 0;
};
Excursion ExcursionBetween(const std::vector<TruthRow>& truth, double t_from, double t_to);

/// The first time at or after t_s at which the plant is under the tracker's commands
/// (guard COMMAND), NaN when never.
double CommandedAgainAfter(const std::vector<TruthRow>& truth, double t_s);
/// Seconds the plant spent under each guard in [t_from, t_to] (indexed by Guard 0..3).
std::array<double, 4> TimeUnderGuard(const std::vector<TruthRow>& truth, double t_from, double t_to);

/// The launcher's hover check on a trace: every sample from t_from on within the bounds
/// of the target (theta about 90 deg, wrapped).
struct HoverVerdict {
  bool pass = false;
  double max_x_error_m = 0.0;
  double max_theta_error_deg = 0.0;
  int samples = 0;
};
HoverVerdict HoverCheck(const std::vector<TruthRow>& truth, double t_from, double target_x_m,
                        double max_x_error_m, double max_theta_error_deg);

/// The same check one sample at a time (the launcher judges the flight live with it). A
/// non-finite state is the worst error, not none; pitch is |theta - 90 deg| wrapped into
/// [0, 180] deg, so a full loop that ends upright is not a 360 deg error, and no pass
/// without a sample.
class HoverJudge {
 public:
  HoverJudge(double max_x_error_m, double max_theta_error_deg)
      : max_x_error_m_(max_x_error_m), max_theta_error_deg_(max_theta_error_deg) {}
  void Add(double x_m, double theta_rad, double target_x_m);
  HoverVerdict verdict() const;

 private:
  double max_x_error_m_;
  double max_theta_error_deg_;
  HoverVerdict v_;
};

/// Mean |x - target_x| over the last `window_s` of the trace, NaN when empty.
double FinalMeanAbsError(const std::vector<TruthRow>& truth, double target_x_m, double window_s);

/// The hot-standby switch in a command trace around a planner fault.
///   fault_s      the fault (the primary killed, stopped, failing, its host cut)
///   recover_s    when the primary may fly again (CONT, RECOVER, its link back); +inf: never
///   grace_s      after the fault, commands from the failed planner's last plan within this
///                are the switch itself (the 50 ms deadline, a keep-alive, a solve in flight)
///   both_fail_s  a second fault that kills the standby too (kill_both); NaN: none. The
///                switch is then to the hover fallback, after which the standby's last plan
///                may be flown for last_plan_s
///   primary_returns  the primary may own the plan again after recover_s (hang, fail,
///                    link cut); false: it comes back as the standby (kill, host crash)
struct SwitchSpec {
  std::string primary = "planner_a";
  std::string standby = "planner_b";
  double fault_s = kNan;
  double recover_s = std::numeric_limits<double>::infinity();
  double grace_s = 0.1;
  double both_fail_s = kNan;
  double last_plan_s = 0.25;
  bool primary_returns = true;
  bool expects_switch = true;
};
struct SwitchResult {
  double latency_ms = kNan;    // fault -> first command from the standby (kill_both: from the
                               // second fault to the first hover command); NaN: no switch
  bool before_primary = false;  // the primary had not flown a plan before the fault
  int non_owner_samples = 0;    // commands from the planner that should not own the plan
  int from_failed_planner = 0;  // of them, from a planner that was dead, hung or failing
  int owner_changes = 0;                 // OwnerChanges, all of them
  int owner_changes_after_recovery = 0;  // OwnerChanges from recover_s on
  bool primary_back = false;    // a command from the primary's plan after recover_s
};
SwitchResult AnalyseSwitch(const std::vector<CommandRow>& commands, const SwitchSpec& spec);

}  // namespace harrier::analysis
