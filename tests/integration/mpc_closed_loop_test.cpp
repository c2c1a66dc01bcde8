// In-process receding horizon loop, the DDS-free core of the paper's experiment
// (sec. 5.3, Fig. 7-8):
//   Simulator (1 kHz) -> Ekf (200 Hz) -> planner::PlannerCore (the planner process's core:
//   every solve_period from the newest estimate, with its input tie, warm starts, publish
//   check and real-time iterations; a plan applies from when it "arrives", one period
//   later) -> tracker::Tracker (the tracker process's core: mode machine, gain schedule,
//   inner theta loop, altitude integral) -> Simulator.
// From the 6 m horizontal offset the fan must reach hover: |x error| < 5 cm within 20 s,
// also after a 0.2 s stall of the control side near hover. HARRIER_MPC_LOOP_TRACE=1
// prints the loop every 0.2 s.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>  // getenv: HARRIER_MPC_LOOP_TRACE=1 prints the loop every 0.2 s
#include <limits>
#include <optional>
#include <vector>

#include "harrier/estimator/ekf.hpp"
#include "harrier/io_bridge/hover_hold.hpp"
#include "harrier/io_bridge/simulator.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/plan_check.hpp"
#include "harrier/planner/planner_core.hpp"
#include "harrier/tracker/tracker.hpp"

namespace harrier {
namespace {

using model::kPi;
constexpr double kControlPeriodS = 0.005;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int64_t kClockOriginNs = 1'000'000'000;  // the loop's t = 0 on the tracker's clock

struct MpcRun {
  double max_abs_x_after_20s = 0.0;
  double max_theta_err_deg_after_20s = 0.0;
  double peak_fxb_n = 0.0;
  int solves = 0;
  int failures = 0;
  int cold_checks = 0;
  int cold_kept = 0;
  double final_x = 0.0;
  double final_z = 0.0;
  double mean_z_last_5s = 0.0;
  double last_z_outside_1cm_s = 0.0;  // the last time |z - z_target| > 1 cm
  double integral_force_n = 0.0;      // the altitude integral at the end
  double min_truth_clearance_m = std::numeric_limits<double>::infinity();
  double worst_plan_input_excess_n = 0.0;  // CheckPlan over every published plan
  double min_plan_clearance_m = std::numeric_limits<double>::infinity();  // plans published
  double solve_ms_p50 = 0.0;
  double solve_ms_p99 = 0.0;
  double rms_position_error_m = 0.0;  // truth against the target, over the whole run
  int real_time_plans = 0;            // plans from a real-time iteration's feedback
  double prepare_ms_p50 = 0.0;
  double prepare_ms_p99 = 0.0;
  // Per applied plan, the largest pitch-dynamics residual (eq. 20) on a 200-point grid over
  // its horizon: the median and the largest over the plans [N m].
  double plan_residual_p50 = 0.0;
  double plan_residual_max = 0.0;
  // A cut of the control side (LoopOptions::cut_at_s): from the cut until 1 s after it
  // ended, the largest distance from the position at the cut and pitch off upright, the
  // plant's z range, and its speed and pitch when the cut began.
  double cut_max_dx_m = 0.0, cut_max_dz_m = 0.0, cut_max_pitch_deg = 0.0;
  double cut_z_min_m = kInf, cut_z_max_m = -kInf;
  double cut_speed_mps = 0.0, cut_pitch_deg = 0.0;
};

// Defaults as deployed (deploy/planner.pbtxt): replanning at 100 Hz, |F_Zb| <= 3 N.
struct LoopOptions {
  double horizon_s = 3.0;
  double clf_gamma = 0.075;
  double solve_period_s = 0.01;
  double duration_s = 24.0;
  double fzb_max_abs_n = 3.0;
  double cold_check_ratio = planner::HoverMpcConfig{}.cold_check_ratio;
  // A scheduling stall of the whole control side (a 2-core VM stalls threads ~100 ms at p99):
  // from stall_at_s for stall_s the plant runs on with the last command, nothing else runs.
  double stall_at_s = -1.0;
  double stall_s = 0.0;
  double stall_every_s = 0.0;  // > 0: the stall repeats with this period from stall_at_s
  double start_x_m = -6.0;
  // An unannounced payload: the plant's mass and weight this fraction heavier than the
  // model of the estimator, planner and tracker.
  double payload_fraction = 0.0;
  tracker::AltitudeIntegratorConfig integrator;  // ki 0: off
  // The planner's solve budget: 0, none (this loop does not run in real time); a solve with
  // many active region rows can take long, and the budget ends it as in the planner.
  double max_solve_time_s = 0.0;
  // Points between breakpoints for the input bounds and regions (HoverMpcConfig), as
  // deployed: the paper's problem has none, and its plans then leave the bounds between
  // breakpoints often enough that the planner's publish check (CheckPlan) refuses one solve
  // in 3-20 at T = 1.5 and 6 s.
  int intermediate_points = 3;
  std::vector<model::KeepOutCircle> circles;     // the planner's environment
  std::vector<model::KeepOutBox> boxes;
  // Real-time iterations (RecedingHorizonConfig::real_time_iterations) in place of full
  // solves.
  bool real_time = false;
  // A cut link between the control side and the plant: from cut_at_s for cut_s no command
  // reaches the plant; io_bridge holds the last one for its command timeout, then its hover
  // hold (hover_hold.hpp, fed every measurement all along) flies it until commands return.
  double cut_at_s = -1.0;
  double cut_s = 0.0;
  double command_timeout_s = 0.12;
};

MpcRun RunMpcLoop(const LoopOptions& opt) {
  const double horizon_s = opt.horizon_s;
  const double solve_period_s = opt.solve_period_s;
  const double duration_s = opt.duration_s;
  io_bridge::SimConfig sim_config;
  sim_config.initial_state = model::DuctedFan::HoverState(opt.start_x_m, 0.0);
  const model::DuctedFan fan(sim_config.fan);
  sim_config.fan.mass_kg *= 1.0 + opt.payload_fraction;
  sim_config.fan.mg_eff_n *= 1.0 + opt.payload_fraction;
  io_bridge::Simulator sim(sim_config);
  estimator::EkfConfig ekf_config;
  estimator::Ekf ekf(fan, ekf_config);
  // The tracker as deployed (deploy/tracker.pbtxt), on the loop's clock.
  tracker::TrackerNodeConfig tracker_config;
  tracker_config.params = fan.params();
  tracker_config.law.theta_kp_n_per_rad = 1.0;
  tracker_config.law.theta_kd_n_s_per_rad = 0.2;
  tracker_config.modes.state_timeout_s = 0.06;
  tracker_config.modes.hover_max_position_error_m = 0.5;
  tracker_config.integral = opt.integrator;
  tracker_config.target_x_m = 0.0;
  tracker_config.target_z_m = 0.0;
  tracker::Tracker tracker(tracker_config);
  const auto to_ns = [](double t_s) { return kClockOriginNs + static_cast<int64_t>(std::llround(t_s * 1e9)); };
  planner::HoverMpcConfig mpc;
  mpc.horizon_s = horizon_s;
  mpc.clf_gamma = opt.clf_gamma;
  mpc.fzb_min_n = -opt.fzb_max_abs_n;
  mpc.fzb_max_n = opt.fzb_max_abs_n;
  // The deployed sizing (deploy/planner.pbtxt): 16 breakpoints, 12 coefficients per
  // output. With 4 intervals (8 coefficients) at 11 breakpoints the plan violates the pitch
  // dynamics between breakpoints and this loop limit-cycles at +-0.3 m even from hover.
  mpc.num_breakpoints = 16;
  mpc.intermediate_points = opt.intermediate_points;
  mpc.spline.intervals = 8;
  mpc.max_z_excursion_m = 0.7;  // the stand's travel, as deployed
  mpc.solver.max_solve_time_s = opt.max_solve_time_s;
  mpc.cold_check_ratio = opt.cold_check_ratio;
  mpc.circles = opt.circles;
  mpc.boxes = opt.boxes;
  model::Customization environment;
  environment.circles = opt.circles;
  environment.boxes = opt.boxes;
  planner::PlannerCoreConfig core_config;
  core_config.hover.mpc = mpc;
  core_config.hover.warmup_solves = 0;  // the paper's loop flies its first plan
  core_config.hover.real_time_iterations = opt.real_time;
  int64_t clock_ns = to_ns(0.0);
  planner::PlannerCore planner(core_config, to_ns(0.0), [&clock_ns] { return clock_ns; });
  planner::MissionInput mission;
  mission.has_mission = true;
  mission.target = planner::HoverTarget{0.0, 0.0};
  io_bridge::HoverHoldConfig hold_config;
  hold_config.fan = sim_config.fan;
  io_bridge::HoverHold hold(hold_config);
  model::InputVector last_command = fan.HoverInput();
  bool holding = false;
  double cut_x0 = 0.0, cut_z0 = 0.0;

  std::optional<planner::PlannerSolution> active;   // applied trajectory
  std::optional<planner::PlannerSolution> pending;  // computed, not yet arrived
  double pending_arrival_s = 0.0;
  double next_solve_s = 0.0;
  MpcRun run;
  const planner::HoverTarget target{0.0, 0.0};
  const int steps = static_cast<int>(std::lround(duration_s / kControlPeriodS));
  double next_stall_s = opt.stall_at_s >= 0.0 ? opt.stall_at_s : kInf;
  std::vector<double> solve_ms, prepare_ms, plan_residuals;
  double sum_sq_error = 0.0;
  for (int k = 0; k < steps; ++k) {
    const double t = sim.time_s();
    if (t >= next_stall_s) {
      next_stall_s = opt.stall_every_s > 0.0 ? next_stall_s + opt.stall_every_s : kInf;
      while (sim.time_s() < t + opt.stall_s) sim.Step(kControlPeriodS);
      k += static_cast<int>(std::lround(opt.stall_s / kControlPeriodS));
      continue;
    }
    // One measurement a step, fused by both estimators (a second draw would change the
    // noise every other flight of this loop sees).
    const model::PositionVector y = sim.Measure();
    ekf.Update(t, y);
    hold.OnMeasurement(t, y);
    if (pending && t >= pending_arrival_s) {
      active = std::move(pending);
      pending.reset();
      tracker::TrajectorySample sample;
      sample.spline = active->trajectory;
      sample.t_start_ns = to_ns(active->t0_s);
      sample.received_ns = to_ns(t);
      sample.source = "planner";
      sample.seq = static_cast<uint64_t>(run.solves);
      tracker.OnTrajectory(std::move(sample));
    }
    if (ekf.initialized() && t >= next_solve_s) {
      clock_ns = to_ns(t);  // the loop's time stands still while the planner solves
      // Every plan the tracker gets passed the core's CheckPlan; its margins are recorded.
      const planner::PlannerCore::Serializer observe = [&](const planner::PlannerSolution& s, std::string*) {
        const planner::PlanCheck check = planner::CheckPlan(mpc, s.trajectory);
        run.worst_plan_input_excess_n = std::max(run.worst_plan_input_excess_n, check.worst_input_excess_n);
        run.min_plan_clearance_m = std::min(run.min_plan_clearance_m, check.min_clearance_m);
        return true;
      };
      const planner::CoreStep step =
          planner.Step(planner::Estimate{ekf.state(), to_ns(t)}, mission, to_ns(t), observe);
      const planner::PlannerSolution& s = step.step.solution;
      run.real_time_plans += s.real_time && s.ok() ? 1 : 0;
      ++run.solves;
      solve_ms.push_back(1e3 * s.solve_time_s);
      if (step.step.outcome == planner::StepOutcome::kPublish) {
        double residual = 0.0;
        for (int i = 0; i <= 200; ++i) {
          const model::DesiredPoint d =
              model::EvaluateDuctedFanTrajectory(fan.params(), s.trajectory, s.trajectory.horizon_s * i / 200);
          residual = std::max(residual, std::abs(d.dynamics_residual_n_m));
        }
        plan_residuals.push_back(residual);
        pending = s;
        pending->t0_s = 1e-9 * static_cast<double>(step.step.t0_ns - to_ns(0.0));
        pending_arrival_s = t + solve_period_s;  // delta_c(i): applied from when it arrives
      } else {
        ++run.failures;
      }
      next_solve_s = t + solve_period_s;
      if (opt.real_time && step.step.outcome == planner::StepOutcome::kPublish) {
        prepare_ms.push_back(1e3 * planner.Prepare(to_ns(next_solve_s)));
      }
    }
    const std::optional<tracker::PlantCommand> command =
        tracker.OnEstimate({ekf.state(), to_ns(t), to_ns(t)}, to_ns(t), to_ns(t));
    model::InputVector u = command ? command->u : last_command;
    const bool cut = opt.cut_at_s >= 0.0 && t >= opt.cut_at_s && t < opt.cut_at_s + opt.cut_s;
    if (opt.cut_at_s >= 0.0 && t >= opt.cut_at_s && t < opt.cut_at_s + opt.cut_s + 1.0) {
      const model::StateVector& q = sim.truth();
      if (run.cut_z_min_m == kInf) {
        cut_x0 = q(model::kX);
        cut_z0 = q(model::kZ);
        run.cut_speed_mps = std::abs(q(model::kXDot));
        run.cut_pitch_deg = (q(model::kTheta) - kPi / 2) * 180 / kPi;
      }
      run.cut_max_dx_m = std::max(run.cut_max_dx_m, std::abs(q(model::kX) - cut_x0));
      run.cut_max_dz_m = std::max(run.cut_max_dz_m, std::abs(q(model::kZ) - cut_z0));
      run.cut_max_pitch_deg =
          std::max(run.cut_max_pitch_deg, std::abs(q(model::kTheta) - kPi / 2) * 180 / kPi);
      run.cut_z_min_m = std::min(run.cut_z_min_m, q(model::kZ));
      run.cut_z_max_m = std::max(run.cut_z_max_m, q(model::kZ));
    }
    if (cut) {
      // The plant sees the last command until the timeout, then the hold.
      u = last_command;
      if (t >= opt.cut_at_s + opt.command_timeout_s) {
        if (!holding) holding = hold.Engage(t);
        if (const std::optional<model::InputVector> held = hold.Command(t)) u = *held;
      }
    } else {
      holding = false;
      last_command = u;
    }
    if (command && std::getenv("HARRIER_MPC_LOOP_TRACE") != nullptr && k % 40 == 0) {
      std::printf("t %6.2f x %+7.3f z %+7.3f th %+7.2f vx %+6.3f thdot %+6.3f | xd %+7.3f zd %+7.3f thd %+7.2f vxd %+6.3f thdotd %+6.3f | ud %5.2f %+5.2f u %5.2f %+5.2f %s\n",
                  t, sim.truth()(0), sim.truth()(1), sim.truth()(2) * 180 / kPi, sim.truth()(3), sim.truth()(5),
                  command->x_d(0), command->x_d(1), command->x_d(2) * 180 / kPi, command->x_d(3), command->x_d(5),
                  command->u_d(0), command->u_d(1), u(0), u(1), tracker::ToString(command->mode));
    }
    sim.SetCommand(u);
    ekf.SetInput(u);
    hold.SetInput(sim.command());
    sim.Step(kControlPeriodS);
    run.peak_fxb_n = std::max(run.peak_fxb_n, sim.applied()(0));
    run.min_truth_clearance_m = std::min(
        run.min_truth_clearance_m,
        model::RegionClearance(environment, sim.truth()(model::kX), sim.truth()(model::kZ)));
    const double z_err = sim.truth()(model::kZ) - target.z_m;
    sum_sq_error += std::pow(sim.truth()(model::kX) - target.x_m, 2) + z_err * z_err;
    if (std::abs(z_err) > 0.01) run.last_z_outside_1cm_s = sim.time_s();
    if (sim.time_s() >= duration_s - 5.0) run.mean_z_last_5s += z_err * kControlPeriodS / 5.0;
    if (sim.time_s() >= 20.0) {
      run.max_abs_x_after_20s = std::max(run.max_abs_x_after_20s, std::abs(sim.truth()(model::kX)));
      run.max_theta_err_deg_after_20s =
          std::max(run.max_theta_err_deg_after_20s,
                   std::abs(sim.truth()(model::kTheta) - kPi / 2) * 180.0 / kPi);
    }
  }
  run.final_x = sim.truth()(model::kX);
  run.final_z = sim.truth()(model::kZ);
  run.integral_force_n = tracker.stats().integral_force_n;
  run.cold_checks = static_cast<int>(planner.hover().counters().cold_checks);
  run.cold_kept = static_cast<int>(planner.hover().counters().cold_kept);
  if (!solve_ms.empty()) {
    std::sort(solve_ms.begin(), solve_ms.end());
    run.solve_ms_p50 = solve_ms[solve_ms.size() / 2];
    run.solve_ms_p99 = solve_ms[solve_ms.size() * 99 / 100];
  }
  if (!prepare_ms.empty()) {
    std::sort(prepare_ms.begin(), prepare_ms.end());
    run.prepare_ms_p50 = prepare_ms[prepare_ms.size() / 2];
    run.prepare_ms_p99 = prepare_ms[prepare_ms.size() * 99 / 100];
  }
  run.rms_position_error_m = std::sqrt(sum_sq_error / std::max(steps, 1));
  if (!plan_residuals.empty()) {
    std::sort(plan_residuals.begin(), plan_residuals.end());
    run.plan_residual_p50 = plan_residuals[plan_residuals.size() / 2];
    run.plan_residual_max = plan_residuals.back();
  }
  return run;
}

class MpcClosedLoopTest : public ::testing::TestWithParam<double> {};

class RealTimeIterationLoopTest : public ::testing::TestWithParam<double> {};

TEST_P(RealTimeIterationLoopTest, SettlesLikeFullConvergenceWithAPlanForEveryEstimate) {
  // Given the 6 m maneuver at 200 Hz (a plan for every estimate), with full solves and
  // with one real-time iteration per estimate
  LoopOptions opt;
  opt.horizon_s = GetParam();
  opt.solve_period_s = kControlPeriodS;
  const MpcRun full = RunMpcLoop(opt);
  opt.real_time = true;
  const MpcRun rti = RunMpcLoop(opt);
  std::printf("T %.1f: full max|x| %.4f rms %.4f p50 %.3f ms, pitch residual p50 %.2e max %.3f N m, failures %d | rti max|x| "
              "%.4f rms %.4f, %d of %d plans real-time, feedback p50 %.3f p99 %.3f ms, preparation p50 %.3f "
              "p99 %.3f ms, pitch residual p50 %.2e max %.3f N m, failures %d\n",
              opt.horizon_s, full.max_abs_x_after_20s, full.rms_position_error_m, full.solve_ms_p50,
              full.plan_residual_p50, full.plan_residual_max, full.failures, rti.max_abs_x_after_20s,
              rti.rms_position_error_m,
              rti.real_time_plans, rti.solves, rti.solve_ms_p50, rti.solve_ms_p99, rti.prepare_ms_p50,
              rti.prepare_ms_p99, rti.plan_residual_p50, rti.plan_residual_max,
              rti.failures);
  // Then the real-time iterations settle as well, as close to the target
  EXPECT_LT(rti.max_abs_x_after_20s, 0.05);
  EXPECT_LT(rti.rms_position_error_m, 1.1 * full.rms_position_error_m + 0.01);
  // And most plans come from a single iteration
  EXPECT_GT(rti.real_time_plans, rti.solves * 9 / 10);
  // and no more plans are refused than of full convergence (at T = 6 s both refuse the first
  // 0.25 s of plans: their F_Xb leaves the bound by 0.05-0.08 N between evaluation points)
  EXPECT_LE(rti.failures, full.failures);
}
INSTANTIATE_TEST_SUITE_P(PaperHorizon, RealTimeIterationLoopTest, ::testing::Values(1.5, 3.0, 6.0));

TEST_P(MpcClosedLoopTest, SixMetreOffsetReachesHoverWithTheClf) {
  const double horizon_s = GetParam();
  LoopOptions opt;
  opt.horizon_s = horizon_s;
  const MpcRun run = RunMpcLoop(opt);
  RecordProperty("max_abs_x_after_20s", std::to_string(run.max_abs_x_after_20s));
  std::printf("T = %.1f s: max |x| after 20 s = %.4f m, max |theta err| = %.3f deg, final (%.4f, "
              "%.4f), peak F_Xb %.2f N, %d solves, %d failures, %d Lyapunov checks (%d cold plans kept)\n",
              horizon_s, run.max_abs_x_after_20s, run.max_theta_err_deg_after_20s, run.final_x,
              run.final_z, run.peak_fxb_n, run.solves, run.failures, run.cold_checks, run.cold_kept);
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
  EXPECT_LE(run.peak_fxb_n, 12.0 + 1e-9);  // the actuator limit (the plan's own bound is 9 N)
  EXPECT_LT(run.failures, run.solves / 20);
}

INSTANTIATE_TEST_SUITE_P(PaperHorizon, MpcClosedLoopTest, ::testing::Values(1.5, 2.0, 3.0, 4.0, 6.0));

TEST(MpcClosedLoopTest, WithoutTheClfAOneSecondHorizonDoesNotSettle) {
  // Paper sec. 5.3: "tests omitting the terminal cost ... lead to instability". In this loop
  // the horizons of Fig. 8 (1.5-6 s) settle with or without it (docs/ntg.md); the paper's
  // shortest, T = 1 s, shows the CLF's effect, on the paper's problem (bounds at the
  // breakpoints only).
  LoopOptions with_clf;
  with_clf.horizon_s = 1.0;
  with_clf.intermediate_points = 0;
  LoopOptions without_clf = with_clf;
  without_clf.clf_gamma = 0.0;
  const MpcRun a = RunMpcLoop(with_clf);
  const MpcRun b = RunMpcLoop(without_clf);
  std::printf("T = 1.0 s: max |x| after 20 s = %.4f m with the CLF, %.4f m without\n",
              a.max_abs_x_after_20s, b.max_abs_x_after_20s);
  EXPECT_LT(a.max_abs_x_after_20s, 0.05);
  EXPECT_GT(b.max_abs_x_after_20s, 0.15);
}

void PrintStallRun(const char* label, const MpcRun& run) {
  std::printf("%s: max |x| after 20 s = %.4f m, max |theta err| = %.3f deg, %d solves, %d "
              "failures, %d Lyapunov checks (%d cold plans kept)\n",
              label, run.max_abs_x_after_20s, run.max_theta_err_deg_after_20s, run.solves,
              run.failures, run.cold_checks, run.cold_kept);
}

TEST(MpcClosedLoopTest, StaysInHoverThroughAStallEverySecond) {
  // harrier_jitter on a 2-core VM: ~100 ms stalls once a second (docs/design.md). Given T = 3 s
  // and the whole control side stalled for 0.1 s every second from 5 s on (the plant flying
  // on with the last command), the fan stays near hover. Measured: max |x| after 20 s
  // 0.047 m and 2.0 deg with the Lyapunov check; 0.485 m and 30 deg without it. With no
  // stalls: 0.005 m. This is the +-5 cm wobble of the DDS runs on this machine.
  LoopOptions opt;
  opt.horizon_s = 3.0;
  opt.stall_at_s = 5.0;
  opt.stall_s = 0.1;
  opt.stall_every_s = 1.0;
  const MpcRun run = RunMpcLoop(opt);
  PrintStallRun("T = 3.0 s, 0.1 s stall every 1 s", run);
  EXPECT_LT(run.max_abs_x_after_20s, 0.1);
  EXPECT_LT(run.max_theta_err_deg_after_20s, 5.0);
}

TEST(MpcClosedLoopTest, AStallNearHoverIsRecovered) {
  // Given T = 2 s in hover after the 6 m move, when the whole control side stalls for
  // 0.2 s at t = 15 s (the plant flies on with the last command: a 2-core VM's p99 stall).
  // Without the Lyapunov check of the warm start (HoverMpcConfig::cold_check_ratio) the
  // warm-started plans followed a diverging local minimum here: 14 cm and 14 deg after
  // 20 s (measured; on the DDS stack the same run fell to hover LQR at 1 m).
  LoopOptions opt;
  opt.horizon_s = 2.0;
  opt.stall_at_s = 15.0;
  opt.stall_s = 0.2;
  const MpcRun run = RunMpcLoop(opt);
  PrintStallRun("T = 2.0 s, 0.2 s stall at 15 s", run);
  // Then the fan is back in hover: |x| < 5 cm from 20 s on.
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
  EXPECT_LT(run.max_theta_err_deg_after_20s, 5.0);
}

TEST(MpcClosedLoopTest, TheVehicleNeverEntersAKeepOutCircleOnItsPath) {
  // Given a 0.3 m circle on the straight line from the start to the target, and the
  // deployed 0.2 s solve budget (the truth keeps about the planner's 5 cm region margin).
  LoopOptions opt;
  opt.max_solve_time_s = 0.2;
  opt.intermediate_points = 3;
  opt.circles = {{-3.0, 0.0, 0.3}};
  const MpcRun run = RunMpcLoop(opt);
  std::printf("keep-out circle: truth clearance min %.4f m, plans' %.4f m, worst plan input excess "
              "%.3f N, %d failures (refusals included) of %d solves, solve p50 %.2f ms, p99 %.2f ms, "
              "max |x| after 20 s %.4f m\n",
              run.min_truth_clearance_m, run.min_plan_clearance_m, run.worst_plan_input_excess_n,
              run.failures, run.solves, run.solve_ms_p50, run.solve_ms_p99,
              run.max_abs_x_after_20s);
  EXPECT_GT(run.min_truth_clearance_m, 0.0);
  EXPECT_GE(run.min_plan_clearance_m, 0.0);  // of the plans the planner published
  EXPECT_LT(run.failures, run.solves / 100);
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
}

TEST(MpcClosedLoopTest, TheAltitudeIntegralTakesOutAnUnannouncedPayload) {
  // Given hover at the target with the plant 15 % heavier (mass and weight) than the model
  // of the estimator, planner and tracker. Measured: without the integral the loop settles
  // 14 cm low; with k_i = 2 N/(m s) (deploy/tracker.pbtxt) within 1 cm after ~7 s.
  LoopOptions opt;
  opt.start_x_m = 0.0;
  opt.duration_s = 20.0;
  opt.payload_fraction = 0.15;
  const MpcRun without = RunMpcLoop(opt);
  opt.integrator.ki_n_per_m_s = 2.0;
  const MpcRun with = RunMpcLoop(opt);
  std::printf("15 %% payload: mean z over the last 5 s %+.4f m without the integral, %+.4f m "
              "with it (within 1 cm from %.2f s on, F_i %.3f N)\n",
              without.mean_z_last_5s, with.mean_z_last_5s, with.last_z_outside_1cm_s,
              with.integral_force_n);
  EXPECT_GT(without.mean_z_last_5s, 0.05);
  // Then z is within 1 cm of the target within 10 s and stays there, 3 mm on average
  EXPECT_LT(with.last_z_outside_1cm_s, 10.0);
  EXPECT_LT(std::abs(with.mean_z_last_5s), 0.003);
  // And the integral holds about the missing weight, 0.15 m g_eff = 0.6 N
  EXPECT_NEAR(with.integral_force_n, 0.15 * model::DuctedFanParams{}.mg_eff_n, 0.1);
}

TEST(MpcClosedLoopTest, TheSixMetreManeuverEndsAtTheTargetAltitude) {
  // With the initial input tied to the previous plan, the plan's thrust is a state of the
  // loop that nothing pulls back to hover: after the 6 m maneuver the loop settled 1.2 cm
  // high with no model mismatch (measured), its plans' thrust just below hover and the
  // tracker's feedback making up the rest. The altitude integral removes that offset.
  LoopOptions opt;
  opt.duration_s = 30.0;
  opt.integrator.ki_n_per_m_s = 2.0;
  const MpcRun run = RunMpcLoop(opt);
  std::printf("6 m maneuver with the altitude integral: mean z over the last 5 s %+.4f m, "
              "F_i %.3f N, max |x| after 20 s %.4f m\n",
              run.mean_z_last_5s, run.integral_force_n, run.max_abs_x_after_20s);
  EXPECT_LT(std::abs(run.mean_z_last_5s), 0.003);
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
}

TEST(MpcClosedLoopTest, ACutLinkInHoverIsHeldByTheHoverHoldAndTheLoopResumes) {
  // Given the fan hovering at the target 10 s into the flight, when no command reaches the
  // plant for 2 s (the tracker's host cut off)
  LoopOptions opt;
  opt.cut_at_s = 10.0;
  opt.cut_s = 2.0;
  opt.max_solve_time_s = 0.2;
  const MpcRun run = RunMpcLoop(opt);
  std::printf("cut in hover: %.2f m/s, pitch %+.1f deg: moved x %.3f m z %.3f m, pitch %.2f deg\n",
              run.cut_speed_mps, run.cut_pitch_deg, run.cut_max_dx_m, run.cut_max_dz_m,
              run.cut_max_pitch_deg);
  // Then io_bridge's hold keeps it within 10 cm and 5 deg until the loop has it again
  EXPECT_LT(run.cut_max_dx_m, 0.1);
  EXPECT_LT(run.cut_max_dz_m, 0.1);
  EXPECT_LT(run.cut_max_pitch_deg, 5.0);
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
}

TEST(MpcClosedLoopTest, ACutLinkLateInTheManeuverBrakesInsideTheStandAndTheManeuverResumes) {
  // Given the 6 m maneuver 2.5 s in (2.6 m/s, pitched 27 deg to brake), when no command
  // reaches the plant for 2 s. The paper's problem (bounds at the breakpoints only) brings the
  // fan there; with the deployed intermediate points it is at 2.85 m/s and 33 deg, and the
  // hold pitches it to 56 deg while braking.
  LoopOptions opt;
  opt.intermediate_points = 0;
  opt.cut_at_s = 2.5;
  opt.cut_s = 2.0;
  opt.max_solve_time_s = 0.2;
  const MpcRun run = RunMpcLoop(opt);
  std::printf("cut in the maneuver: %.2f m/s, pitch %+.1f deg: moved x %.3f m z %.3f m, pitch %.2f "
              "deg, z in [%.3f, %.3f] m\n",
              run.cut_speed_mps, run.cut_pitch_deg, run.cut_max_dx_m, run.cut_max_dz_m,
              run.cut_max_pitch_deg, run.cut_z_min_m, run.cut_z_max_m);
  // Then the hold brakes it within twice the distance a 30 deg pitch allows
  // (v^2 / (2 g_eff tan 30 deg) = 3.2 m at 2.6 m/s), inside the stand's travel and without
  // pitching past the braking attitude, and the maneuver ends at the target
  const double g_eff = model::DuctedFanParams{}.GravityEff();
  EXPECT_LT(run.cut_max_dx_m, 2.0 * run.cut_speed_mps * run.cut_speed_mps / (2.0 * g_eff * std::tan(kPi / 6)));
  EXPECT_GT(run.cut_z_min_m, -1.0 + 0.1);
  EXPECT_LT(run.cut_z_max_m, 1.0 - 0.1);
  EXPECT_LT(run.cut_max_pitch_deg, 45.0);
  EXPECT_LT(run.max_abs_x_after_20s, 0.05);
}

}  // namespace
}  // namespace harrier
