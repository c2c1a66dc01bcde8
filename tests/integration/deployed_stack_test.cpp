// The deployed stack in one process: the planner, tracker and estimator configured from the
// files in deploy/ through the same translations their processes use (planner_settings.cpp,
// tracker_settings.cpp, ekf_config_from_proto.hpp), and flown as the processes fly them:
//   Simulator (1 kHz) -> Ekf (200 Hz) -> planner::PlannerCore (from the newest estimate at
//   up to max_rate_hz; the plan reaches the tracker one estimate period later)
//   -> tracker::Tracker (every estimate; its watchdog every 5 ms) -> Simulator.
// One planner flies (the deployed tracker waits for two: overridden to one, as the Figure 8
// runner does). What differs from the DDS flights is only time: solves take no simulated
// time, nothing stalls, and so the solve budgets (wall-clock time) are off: a machine stall
// in the middle of a solve would otherwise fail it here with nothing simulated behind it.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "harrier/config/config.hpp"
#include "harrier/estimator/ekf.hpp"
#include "harrier/estimator/ekf_config_from_proto.hpp"
#include "harrier/io_bridge/simulator.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/planner_core.hpp"
#include "harrier/tracker/tracker.hpp"
#include "io_bridge_config.pb.h"
#include "launch_description.hpp"
#include "planner_settings.hpp"
#include "tracker_settings.hpp"

namespace harrier {
namespace {

using model::kPi;
constexpr double kEstimatePeriodS = 0.005;
constexpr int64_t kOriginNs = 1'000'000'000;  // the loop's t = 0 on the nodes' clock

int64_t ToNs(double t_s) { return kOriginNs + static_cast<int64_t>(std::llround(t_s * 1e9)); }

// The deployed stack (deploy/stack.launch.pbtxt) and the configuration each of its
// processes runs with: its file and its `set`.
const config::Launch& Stack() {
  static const config::Launch stack =
      launch::LoadLaunch(std::string(HARRIER_DEPLOY_DIR) + "/stack.launch.pbtxt");
  return stack;
}

// `changes`: what this test flies differently, said as the launch files say it.
template <typename ConfigT>
ConfigT Deployed(const std::string& process, const std::vector<std::string>& changes = {}) {
  const config::Process* p = launch::FindProcess(Stack(), process);
  if (p == nullptr) throw std::runtime_error("the deployed stack has no " + process);
  return dynamic_cast<const ConfigT&>(*launch::EffectiveConfig(*p, changes));
}

struct Flight {
  double max_abs_x_after_20s = 0.0;
  double max_pitch_after_20s_deg = 0.0;
  double max_pitch_deg = 0.0;
  double final_x = 0.0, final_z = 0.0;
  uint64_t plans = 0, failures = 0;
  uint64_t trajectories_refused = 0, owner_changes = 0, releases = 0;
  tracker::Mode final_mode = tracker::Mode::kHover;
};

Flight FlyDeployed(double start_x_m, double duration_s) {
  planner::NodeSettings planner_settings =
      planner::FromConfig(Deployed<config::Planner>("planner_a"));
  planner_settings.core.hover.mpc.solver.max_solve_time_s = 0.0;  // none (see the top)
  planner_settings.core.forward.mpc.solver.max_solve_time_s = 0.0;
  const tracker::TrackerNodeConfig tracker_config = tracker::TrackerNodeConfigFrom(
      Deployed<config::Tracker>("tracker", {"min_ready_planners: 1"}));  // one planner here
  const estimator::EkfConfig ekf_config =
      estimator::EkfConfigFromProto(Deployed<config::Estimator>("estimator"));

  io_bridge::SimConfig sim_config;
  sim_config.initial_state = model::DuctedFan::HoverState(start_x_m, 0.0);
  io_bridge::Simulator sim(sim_config);
  const model::DuctedFan fan(tracker_config.params);
  estimator::Ekf ekf(fan, ekf_config);
  int64_t clock_ns = ToNs(0.0);
  planner::PlannerCore planner(planner_settings.core, clock_ns, [&clock_ns] { return clock_ns; });
  tracker::Tracker tracker(tracker_config);
  const planner::PlannerCore::Serializer accept = [](const planner::PlannerSolution&, std::string*) { return true; };
  planner::MissionInput mission;
  mission.has_mission = true;  // the launcher's mission: hover at the origin
  tracker.SetHoverTarget(0.0, 0.0);

  const int64_t solve_period_ns = static_cast<int64_t>(1e9 / planner_settings.max_rate_hz);
  int64_t next_solve_ns = 0;
  std::optional<tracker::TrajectorySample> in_flight;  // published, not yet received
  Flight f;
  model::InputVector u = fan.HoverInput();
  const int steps = static_cast<int>(std::lround(duration_s / kEstimatePeriodS));
  for (int k = 0; k < steps; ++k) {
    const double t = sim.time_s();
    const int64_t now = ToNs(t);
    clock_ns = now;
    ekf.Update(t, sim.Measure());
    if (in_flight) {
      in_flight->received_ns = now;
      tracker.OnTrajectory(std::move(*in_flight));
      in_flight.reset();
    }
    if (ekf.initialized() && now >= next_solve_ns) {
      next_solve_ns = now + solve_period_ns;
      const planner::CoreStep step =
          planner.Step(planner::Estimate{ekf.state(), now}, mission, now, accept);
      if (step.step.outcome == planner::StepOutcome::kPublish) {
        ++f.plans;
        tracker::TrajectorySample sample;
        sample.spline = step.step.solution.trajectory;
        sample.t_start_ns = step.step.t0_ns;
        sample.source = "planner_a";
        sample.seq = f.plans;
        in_flight = std::move(sample);
      } else if (step.step.outcome == planner::StepOutcome::kFailed) {
        ++f.failures;
      }
      tracker.OnPlannerStatus({"planner_a", planner_settings.ownership_strength, planner.publishing(),
                               planner.customization_version(), now},
                              planner.ready());
    }
    if (ekf.initialized()) {
      if (const auto c = tracker.OnEstimate({ekf.state(), now, now}, now, now)) u = c->u;
    }
    if (tracker.OnWatchdogTick(now)) ++f.releases;
    sim.SetCommand(u);
    ekf.SetInput(sim.command());
    sim.Step(kEstimatePeriodS);
    const model::StateVector& q = sim.truth();
    const double pitch_deg = std::abs(q(model::kTheta) - kPi / 2) * 180.0 / kPi;
    f.max_pitch_deg = std::max(f.max_pitch_deg, pitch_deg);
    if (sim.time_s() >= 20.0) {
      f.max_abs_x_after_20s = std::max(f.max_abs_x_after_20s, std::abs(q(model::kX)));
      f.max_pitch_after_20s_deg = std::max(f.max_pitch_after_20s_deg, pitch_deg);
    }
  }
  f.final_x = sim.truth()(model::kX);
  f.final_z = sim.truth()(model::kZ);
  const tracker::TrackerStats s = tracker.stats();
  f.trajectories_refused = s.trajectories_refused;
  f.owner_changes = s.owner_changes;
  f.final_mode = tracker.mode();
  return f;
}

TEST(DeployedStackTest, FliesTheSixMetreManeuverToHover) {
  // The paper's receding horizon experiment as deployed (io_bridge starts the fan 6 m off)
  const double start_x_m = Deployed<config::IoBridge>("io_bridge").sim().initial_state(0);
  ASSERT_EQ(start_x_m, -6.0);
  const Flight f = FlyDeployed(start_x_m, 24.0);
  std::printf("deployed 6 m maneuver: max |x| after 20 s %.4f m, pitch after 20 s %.2f deg (max %.1f deg "
              "over the flight), final (%.4f, %.4f), %llu plans, %llu failed solves, %llu refused by the "
              "tracker, %llu releases\n",
              f.max_abs_x_after_20s, f.max_pitch_after_20s_deg, f.max_pitch_deg, f.final_x, f.final_z,
              static_cast<unsigned long long>(f.plans), static_cast<unsigned long long>(f.failures),
              static_cast<unsigned long long>(f.trajectories_refused),
              static_cast<unsigned long long>(f.releases));
  // Then it hovers at the target within the launcher's hover check (5 cm, 1 deg)
  EXPECT_LT(f.max_abs_x_after_20s, 0.05);
  EXPECT_LT(f.max_pitch_after_20s_deg, 1.0);
  EXPECT_LT(std::abs(f.final_z), 0.05);
  // flying the planner's plans all along: every one taken, no release, no fallback
  EXPECT_EQ(f.final_mode, tracker::Mode::kTrajectory);
  EXPECT_EQ(f.trajectories_refused, 0u);
  EXPECT_EQ(f.releases, 0u);
  EXPECT_GT(f.plans, 2000u);
}

TEST(DeployedStackTest, HoldsHover) {
  const Flight f = FlyDeployed(0.0, 21.0);
  std::printf("deployed hover: max |x| after 20 s %.4f m, max pitch %.2f deg, %llu failed solves\n",
              f.max_abs_x_after_20s, f.max_pitch_deg, static_cast<unsigned long long>(f.failures));
  EXPECT_LT(f.max_abs_x_after_20s, 0.02);
  EXPECT_LT(f.max_pitch_deg, 1.0);
  EXPECT_EQ(f.failures, 0u);
}

// The planners of the stack fly one problem: the primary and the hot standby differ in their
// ownership strength only (so do the rig's restarted primary: its restart_set names only
// the strength). A field changed for one of them alone is a drift that failover would fly
// only after a fault.
TEST(DeployedStackTest, BothPlannersFlyOneProblemButForTheirStrength) {
  namespace pb = google::protobuf;
  config::Planner primary = Deployed<config::Planner>("planner_a");
  config::Planner standby = Deployed<config::Planner>("planner_b");
  EXPECT_GT(primary.ownership_strength(), standby.ownership_strength());
  primary.clear_ownership_strength();
  standby.clear_ownership_strength();
  pb::util::MessageDifferencer diff;
  std::string report;
  diff.ReportDifferencesToString(&report);
  EXPECT_TRUE(diff.Compare(primary, standby)) << "planner_b differs from planner_a:\n" << report;
}

// A mission the planners refuse for its target the tracker refuses too (its hover fallback
// would chase it otherwise): both hold one arena.
TEST(DeployedStackTest, PlannersAndTrackerHoldOneArena) {
  const model::Arena planner = planner::FromConfig(Deployed<config::Planner>("planner_a")).core.arena;
  const model::Arena tracker =
      tracker::TrackerNodeConfigFrom(Deployed<config::Tracker>("tracker")).arena;
  EXPECT_EQ(planner.x_min_m, tracker.x_min_m);
  EXPECT_EQ(planner.x_max_m, tracker.x_max_m);
  EXPECT_EQ(planner.z_min_m, tracker.z_min_m);
  EXPECT_EQ(planner.z_max_m, tracker.z_max_m);
  // and the stand's travel (io_bridge's) contains it
  const config::IoBridge io = Deployed<config::IoBridge>("io_bridge");
  const io_bridge::SimConfig sim;
  EXPECT_GE(planner.z_min_m, io.sim().has_z_min_m() ? io.sim().z_min_m() : sim.z_min_m);
  EXPECT_LE(planner.z_max_m, io.sim().has_z_max_m() ? io.sim().z_max_m() : sim.z_max_m);
}

}  // namespace
}  // namespace harrier
