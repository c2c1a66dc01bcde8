#include "harrier/examples/min_time.hpp"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "harrier/model/ducted_fan_trajectory.hpp"

namespace harrier::examples {
namespace {

TEST(MinTimeTest, ConvergesColdThenWarmAfterMovingTheGoal) {
  // Given the paper's minimum-time problem (3 x 12 coefficients + T, 21 breakpoints).
  MinTimeConfig cfg;
  ntg::NtgSolver solver(MakeMinTimeProblem(cfg));
  ASSERT_TRUE(solver.SetGuess(MinTimeLinearGuess(cfg)));
  // When solved cold.
  const ntg::NtgResult cold = solver.Solve();
  std::printf("min-time cold: %s T = %.4f s, viol %.1e, %d outer / %d inner, %.0f us\n",
              ToString(cold.status), cold.horizon_s, cold.max_violation, cold.outer_iterations,
              cold.inner_iterations, 1e6 * cold.solve_time_s);
  ASSERT_TRUE(cold.ok()) << cold.message;
  for (int i = 0; i < cfg.num_breakpoints; ++i) {
    const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(
        cfg.params, cold.trajectory, cold.horizon_s * i / (cfg.num_breakpoints - 1));
    EXPECT_LE(d.input(0), cfg.fxb_max_n + 1e-6);
    EXPECT_GE(d.input(0), cfg.fxb_min_n - 1e-6);
    EXPECT_LE(std::abs(d.input(1)), cfg.fzb_max_n + 1e-6);
  }
  const model::DesiredPoint end = model::EvaluateDuctedFanTrajectory(cfg.params, cold.trajectory, cold.horizon_s);
  EXPECT_NEAR(end.state(0), cfg.xf_m, 1e-9);
  // Then warm: the goal moves by 10 cm and the previous solution is the guess.
  ASSERT_TRUE(solver.SetFinalValues(0, {cfg.xf_m + 0.1, 0, 0}));
  const ntg::NtgResult warm = solver.Solve();
  std::printf("min-time warm: %s T = %.4f s, viol %.1e, %d outer / %d inner, %.0f us\n",
              ToString(warm.status), warm.horizon_s, warm.max_violation, warm.outer_iterations,
              warm.inner_iterations, 1e6 * warm.solve_time_s);
  ASSERT_TRUE(warm.ok()) << warm.message;
  EXPECT_GT(warm.horizon_s, cold.horizon_s);
}

TEST(MinTimeTest, GradientCheckerWithFreeFinalTime) {
  MinTimeConfig cfg;
  ntg::NtgSolver solver(MakeMinTimeProblem(cfg));
  std::vector<Eigen::VectorXd> g = MinTimeLinearGuess(cfg);
  for (int i = 0; i < g[0].size(); ++i) {
    g[0](i) += 0.1 * std::sin(1.0 + i);
    g[1](i) += 0.05 * std::cos(2.0 * i);
    g[2](i) += 0.1 * std::sin(3.0 * i);
  }
  ASSERT_TRUE(solver.SetGuess(g));
  const Eigen::VectorXd v = solver.variables();
  const double* params[] = {v.data()};
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-4;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&solver.cost_function(), no_manifolds, nd);
  ceres::GradientChecker::ProbeResults r;
  checker.Probe(params, 1e-5, &r);
  const double err = (r.jacobians[0] - r.numeric_jacobians[0]).cwiseAbs().maxCoeff() /
                     r.jacobians[0].cwiseAbs().maxCoeff();
  EXPECT_LT(err, 1e-6) << r.error_log;
}

}  // namespace
}  // namespace harrier::examples
