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
// The policy (which planner flies, the customization in force, what may be published) is
// planner::PlannerCore (planner_core.hpp); this file holds the DDS entities, the threads
// and the log lines.
//
// Rejoin: after rejoin_after_silence_s without an estimate, or a stall of its own loop of
// rejoin_after_stall_s, the node is torn down and built again with a new DDS participant,
// keeping the mission and the customization in force. The others dropped the old one on lease expiry, and
// with initial peers a dropped participant whose link returns is not always matched
// again; a new participant is discovered as at start-up.
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>

#include "harrier/config/config.hpp"
#include "harrier/services/node.hpp"
#include "planner_io.hpp"
#include "planner_node.hpp"
#include "planner_settings.hpp"

namespace harrier::planner {
namespace {

std::atomic<bool> g_inject_failure{false};
extern "C" void OnInjectSignal(int sig) { g_inject_failure.store(sig == SIGUSR1); }

void InstallInjectionSignals() {
  struct sigaction inject {};
  inject.sa_handler = OnInjectSignal;
  sigemptyset(&inject.sa_mask);
  sigaction(SIGUSR1, &inject, nullptr);
  sigaction(SIGUSR2, &inject, nullptr);
}

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::Planner>(node.config_path, node.config_overrides);
  NodeSettings settings;
  try {
    settings = FromConfig(config);
  } catch (const config::ConfigError& e) {
    throw config::ConfigError("invalid configuration:\n" + node.config_path + ": " + e.what());
  }
  LogSettings(settings);
  InstallInjectionSignals();
  Carried carried;
  for (uint64_t joins = 1;; ++joins) {
    PlannerNode planner(node, settings, /*rejoining=*/joins > 1, carried, g_inject_failure);
    const LoopEnd end = planner.Loop();
    planner.LogSummary();
    if (end == LoopEnd::kShutdown) return services::kExitOk;
    carried = planner.Carry();
    spdlog::info("joining the domain again (participant {}){}", joins + 1,
                 carried.mission.has_mission ? " with the mission in force" : "");
  }
}

}  // namespace
}  // namespace harrier::planner

int main(int argc, char** argv) {
  return harrier::services::RunNode(
      "planner", argc, argv, /*config_required=*/true, nullptr, harrier::planner::Run);
}
