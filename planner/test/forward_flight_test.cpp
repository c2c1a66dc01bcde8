#include "harrier/planner/forward_flight.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_trajectory.hpp"
#include "harrier/model/steady_flight.hpp"

namespace harrier::planner {
namespace {

model::StateVector Hover(double x, double z) { return model::DuctedFan::HoverState(x, z); }

// The plan's state and input along [0, T] on a fine grid stay within the config's bounds,
// and it ends in steady flight at the command.
void ExpectFlyable(const ForwardFlightConfig& cfg, const PlannerSolution& s,
                   const ForwardFlightCommand& cmd, const char* what) {
  ASSERT_TRUE(s.ok()) << what << ": " << s.message;
  const double T = s.trajectory.horizon_s;
  double worst_input = 0.0, worst_phi = 0.0;
  for (int i = 0; i <= 400; ++i) {
    const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, T * i / 400);
    worst_input = std::max({worst_input, d.input(0) - cfg.fxb_max_n, cfg.fxb_min_n - d.input(0),
                            d.input(1) - cfg.fzb_max_n, cfg.fzb_min_n - d.input(1)});
    worst_phi = std::max(worst_phi, std::abs(d.dynamics_residual_n_m));
  }
  EXPECT_LT(worst_input, 0.1) << what;
  EXPECT_LT(worst_phi, 0.05) << what;  // N m, between breakpoints
  const model::DesiredPoint end = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, T);
  const model::SteadyFlight trim = model::SolveSteadyFlight(cfg.params, cmd.velocity_mps);
  EXPECT_NEAR(end.state(model::kXDot), cmd.velocity_mps, 1e-4) << what;
  EXPECT_NEAR(end.state(model::kZ), cmd.z_m, 1e-6) << what;
  EXPECT_NEAR(end.state(model::kTheta), trim.theta_rad, 1e-6) << what;
  EXPECT_NEAR(end.input(0), trim.input(0), 1e-3) << what;
}

TEST(ForwardFlightMpcTest, PaperParameterizationHas37Variables) {
  const ForwardFlightConfig cfg;
  EXPECT_EQ(3 * cfg.spline.NumCoefficients() + 1, 37);
  EXPECT_EQ(cfg.num_breakpoints, 21);
}

TEST(ForwardFlightMpcTest, HoverToForwardFlightAndBackFromTheLiveState) {
  // Given the paper's minimum-time setup and the stick sequence of its Figure 5: near hover
  // to forward flight, a large forward velocity to a large negative one, back to hover
  ForwardFlightConfig cfg;
  ForwardFlightMpc mpc(cfg);
  const model::DuctedFan fan(cfg.params);
  model::StateVector x = Hover(0.0, 0.0);
  model::InputVector u = fan.HoverInput();
  const std::vector<ForwardFlightCommand> sticks = {{3.0, 0.0}, {5.0, -0.3}, {5.0, -0.3},
                                                    {-4.0, 0.0}, {-4.0, 0.0}, {0.0, 0.0}};
  double t = 0.0;
  for (const ForwardFlightCommand& cmd : sticks) {
    // When solving from the state the previous plan reached 2 s later (delta = 2 s)
    const PlannerSolution s = mpc.Solve(t, x, u, cmd);
    std::printf("v %+.1f z %+.1f: T %.2f s, %.1f ms, %d SQP iterations, warm %d\n",
                cmd.velocity_mps, cmd.z_m, s.trajectory.horizon_s, 1e3 * s.solve_time_s,
                s.outer_iterations, s.warm_started);
    // Then every plan converges, respects the bounds and ends in steady flight
    ExpectFlyable(cfg, s, cmd, "plan");
    EXPECT_GT(s.trajectory.horizon_s, 0.2);
    EXPECT_LT(s.trajectory.horizon_s, 20.0);
    const double T = s.trajectory.horizon_s;
    if (T >= 2.0) {
      const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, 2.0);
      x = d.state;
      u = d.input;
    } else {  // steady flight after T
      const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, T);
      x = d.state;
      x(model::kX) += d.state(model::kXDot) * (2.0 - T);
      u = d.input;
    }
    t += 2.0;
  }
}

TEST(ForwardFlightMpcTest, BadCommandsAreRefusedWithTheirReason) {
  ForwardFlightMpc mpc(ForwardFlightConfig{});
  const model::StateVector x = Hover(0.0, 0.0);
  const model::InputVector u(4.0, 0.0);
  PlannerSolution s = mpc.Solve(0.0, x, u, {9.0, 0.0});
  EXPECT_EQ(s.status, ntg::NtgStatus::kInvalidInput);
  EXPECT_NE(s.message.find("velocity_mps = 9"), std::string::npos) << s.message;
  s = mpc.Solve(0.0, x, u, {1.0, NAN});
  EXPECT_EQ(s.status, ntg::NtgStatus::kInvalidInput);
  EXPECT_NE(s.message.find("z_m"), std::string::npos) << s.message;
}

TEST(ForwardFlightConfigTest, OnlyCommandsWhoseSteadyFlightTheBoundsHoldAreAccepted) {
  // Given F_Xb^max = 3.5 N: below the hover thrust (4 N), above that of fast flight (lift
  // carries part of the weight: 2.6 N at 6 m/s)
  ForwardFlightConfig cfg;
  cfg.fxb_max_n = 3.5;
  EXPECT_EQ(cfg.Validate(), "");
  // Then hover is refused with the reason, and 6 m/s accepted
  const std::string hover = cfg.ValidateCommand({0.0, 0.0});
  EXPECT_NE(hover.find("not inside the input bounds"), std::string::npos) << hover;
  EXPECT_EQ(cfg.ValidateCommand({6.0, 0.0}), "");
  cfg = ForwardFlightConfig{};
  cfg.max_velocity_mps = -1.0;
  EXPECT_NE(cfg.Validate().find("max_velocity_mps"), std::string::npos);
}

}  // namespace
}  // namespace harrier::planner

namespace harrier::planner {
namespace {
TEST(ForwardFlightMpcTest, EverySolveOfASixtySecondStickProfileConverges) {
  // Given the paper's minimum-time setup, replanning every 2 s (delta) from the state the
  // plan in force reached, under a 60 s stick profile like the paper's Figure 5
  const ForwardFlightConfig cfg;
  ForwardFlightMpc mpc(cfg);
  const model::DuctedFan fan(cfg.params);
  // 60 s stick profile (t, v, z) like the paper's Figure 5.
  const double prof[][3] = {{0, 0.5, 0}, {6, 2, 0}, {12, 4, -0.2}, {20, 6, -0.2}, {28, 3, 0},
                            {34, -4, 0}, {42, -2, 0.2}, {48, 0, 0}, {60, 0, 0}};
  model::StateVector x = Hover(0, 0);
  model::InputVector u = fan.HoverInput();
  std::vector<double> ms;
  int ok = 0, n = 0;
  PlannerSolution last;
  bool have = false;
  double t_last = 0;
  for (double t = 0; t < 60; t += 2.0) {
    int k = 0;
    while (prof[k + 1][0] <= t) ++k;
    ForwardFlightCommand cmd{prof[k][1], prof[k][2]};
    if (have) {  // the state 2 s along the plan in force
      const double tau = t - t_last, T = last.trajectory.horizon_s;
      const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(cfg.params, last.trajectory, std::min(tau, T));
      x = d.state;
      if (tau > T) x(0) += d.state(3) * (tau - T);
      u = d.input;
    }
    const PlannerSolution s = mpc.Solve(t, x, u, cmd);
    ++n;
    ms.push_back(1e3 * s.solve_time_s);
    if (s.ok()) { ++ok; last = s; have = true; t_last = t; }
    std::printf("t %4.0f v %+.1f z %+.1f: %s T %.2f %.1f ms it %d warm %d\n", t, cmd.velocity_mps, cmd.z_m,
                s.ok() ? "ok  " : "FAIL", s.trajectory.horizon_s, ms.back(), s.outer_iterations, s.warm_started);
  }
  std::sort(ms.begin(), ms.end());
  std::printf("converged %d/%d, median %.1f ms, max %.1f ms\n", ok, n, ms[ms.size() / 2], ms.back());
  // Then every solve converges
  EXPECT_EQ(ok, n);
}
}  // namespace
}  // namespace harrier::planner
