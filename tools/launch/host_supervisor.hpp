#pragma once
// harrier_launch --deployment FILE --host NAME: starts the part of a deployment placed on
// one host (its discovery servers first, then its processes) with the profile generated
// from the description, restarts what fails as each restart policy says, logs and counts
// every restart with its cause, and stops everything in order on SIGINT/SIGTERM.
//
// What the supervisor decides without a process (the plan of the host's children, when a
// failed one starts again, how the host's part ended) is below RunHost, for its tests.
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "children.hpp"
#include "deployment.hpp"
#include "restart_schedule.hpp"

namespace harrier::launch {

struct HostOptions {
  std::string host;
  std::string run_dir;       // the generated profile goes here
  double duration_s = 0.0;   // 0: until SIGINT/SIGTERM
  std::string summary_json;  // restarts and exits per process, if given
};

/// Exit: 0 every process ended cleanly on request, 1 one failed and was not (or no longer)
/// restarted, 2 the host's part cannot start (a binary or config missing).
int RunHost(const deploy::Deployment& deployment, const HostOptions& options);

/// A restart policy as the schedule takes it, its defaults filled in (deployment.proto).
RestartPolicySpec SpecOf(const config::RestartPolicy& policy);

/// One child of a host's part, as planned.
struct HostChild {
  const config::DeployedProcess* process = nullptr;  // null: a discovery server
  deploy::ServerPlacement server;
  std::vector<std::string> command;          // the first start's
  std::vector<std::string> restart_command;  // a restart's (a process's restart_set added)
  int realtime_priority = 0;  // a discovery server's, set at the spawn (processes: in argv)
  RestartPolicySpec restart;
  Child child;  // name and stop group; not started
};

/// The host's children in start order: its discovery servers, then its processes in the
/// description's order. A process with stop_last stops after the other processes, and the
/// discovery servers after everything (their clients must not lose them while stopping).
std::vector<HostChild> PlanHost(const deploy::Deployment& deployment, const std::string& host,
                                const std::string& bin_dir, const std::string& profiles_file);

/// A supervised child's restarts: its failures in order and, after one, when it starts
/// again (its schedule's back-off from the time of the failure).
class Restarts {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Restarts(const RestartPolicySpec& spec = {}) : schedule_(spec) {}

  /// It ended unexpectedly at `now` (cause: DescribeStatus).
  RestartSchedule::Decision OnFailure(const std::string& cause, Clock::time_point now);
  /// A restart is scheduled and its time has come.
  bool Due(Clock::time_point now) const { return restart_at_ && now >= *restart_at_; }
  /// It was started again (the first start is none).
  void OnRestarted();

  const std::optional<Clock::time_point>& restart_at() const { return restart_at_; }
  const std::vector<std::string>& failures() const { return failures_; }
  const RestartSchedule& schedule() const { return schedule_; }

 private:
  RestartSchedule schedule_;
  std::optional<Clock::time_point> restart_at_;
  std::vector<std::string> failures_;
};

/// A child ended cleanly: asked to stop, it exited with 0, and its restarts were not given
/// up on. The host's part exits 0 only when every child did.
bool EndedCleanly(const Restarts& restarts, int wait_status);

}  // namespace harrier::launch
