#include "harrier/planner/hover_mpc.hpp"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_flat.hpp"
#include "harrier/planner/plan_check.hpp"

namespace harrier::planner {
namespace {

model::StateVector Hover(double x, double z) { return model::DuctedFan::HoverState(x, z); }

TEST(DuctedFanFlatTest, InverseDynamicsMatchesTheModel) {
  // Given a state and input of the plant model, the flat map's inputs from the model's
  // accelerations reproduce the input and a zero third-equation residual.
  const model::DuctedFanParams p;
  model::StateVector q;
  q << 0.3, -0.2, 1.2, 1.5, -0.4, 0.3;
  const model::InputVector u(6.0, 0.7);
  const Eigen::Vector3d acc = model::DuctedFanAccelerations<double>(p, q, u);
  double z[9] = {q(0), q(3), acc(0), q(1), q(4), acc(1), q(2), q(5), acc(2)};
  double x[6], uu[2], phi;
  model::DuctedFanFromFlat(p, z, x, uu, &phi);
  EXPECT_NEAR(uu[0], u(0), 1e-12);
  EXPECT_NEAR(uu[1], u(1), 1e-12);
  EXPECT_NEAR(phi, 0.0, 1e-12);
}

TEST(HoverClfTest, RiccatiSolutionIsPositiveDefinite) {
  const HoverMpcConfig cfg;
  const HoverClf clf = ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<model::StateMatrix>(clf.P).eigenvalues().minCoeff(), 0.0);
  // The residual form reproduces V = gamma x'Px.
  model::StateVector x;
  x << 1, -2, 0.3, 0.5, 0.1, -0.2;
  EXPECT_NEAR(0.5 * (clf.residual_matrix * x).squaredNorm(), cfg.clf_gamma * x.dot(clf.P * x), 1e-9);
}

class HoverMpcHorizonTest : public ::testing::TestWithParam<double> {};

TEST_P(HoverMpcHorizonTest, SixMetreOffsetConvergesColdAndWarmInClosedLoop) {
  // Given the paper's hover MPC with horizon T and the fan hovering 6 m from the target.
  HoverMpcConfig cfg;
  cfg.horizon_s = GetParam();
  HoverMpc planner(cfg);
  const model::DuctedFan plant(cfg.params);
  const HoverTarget target{0.0, 0.0};
  model::StateVector x = Hover(-6.0, 0.0);
  model::InputVector u_prev = plant.HoverInput();
  // When solved cold, then warm every 50 ms while the plant follows the feedforward.
  double t = 0.0;
  const double dt = 0.05;
  double worst_warm_us = 0.0;
  int warm = 0;
  int converged = 0;
  const int solves = 40;
  for (int k = 0; k < solves; ++k) {
    const PlannerSolution s = planner.Solve(t, x, u_prev, target);
    if (k == 0) {
      ASSERT_TRUE(s.ok()) << "cold: " << ToString(s.status) << " " << s.message;
    }
    // Known limitation (docs/ntg.md): an occasional warm solve (and its cold retry) stalls
    // at a violation of ~1e-2; it is returned as kMaxIterations, never thrown.
    if (!s.ok()) {
      std::printf("  solve %d: %s, violation %.2e\n", k, ToString(s.status), s.max_violation);
    }
    converged += s.ok() ? 1 : 0;
    if (k > 0) {
      warm += s.warm_started ? 1 : 0;
      worst_warm_us = std::max(worst_warm_us, 1e6 * s.solve_time_s);
    }
    if (k == 0) {
      std::printf("T = %.1f cold: cost %.4f, %d its, %.0f us\n", cfg.horizon_s, s.cost,
                  s.iterations, 1e6 * s.solve_time_s);
      // The input bound holds at every breakpoint and the start matches x0 exactly.
      for (int i = 0; i < cfg.num_breakpoints; ++i) {
        const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(
            cfg.params, s.trajectory, cfg.horizon_s * i / (cfg.num_breakpoints - 1));
        EXPECT_LE(d.input(0), cfg.fxb_max_n + 1e-6);
        EXPECT_GE(d.input(0), cfg.fxb_min_n - 1e-6);
        EXPECT_NEAR(d.dynamics_residual_n_m, 0.0, 1e-6);
      }
      const model::DesiredPoint d0 = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, 0.0);
      EXPECT_LT((d0.state - x).norm(), 1e-9);
      EXPECT_LT((d0.input - u_prev).norm(), 1e-9);  // the initial-input tie
    }
    // The plant follows the trajectory's feedforward for dt (RK4, 1 ms steps).
    for (int m = 0; m < 50; ++m) {
      const double tau = m * 1e-3;
      const model::InputVector u = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, tau + 5e-4).input;
      const model::StateVector k1 = plant.Derivative(x, u);
      const model::StateVector k2 = plant.Derivative(x + 5e-4 * k1, u);
      const model::StateVector k3 = plant.Derivative(x + 5e-4 * k2, u);
      const model::StateVector k4 = plant.Derivative(x + 1e-3 * k3, u);
      x += 1e-3 / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    u_prev = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, dt).input;
    t += dt;
  }
  std::printf("T = %.1f: %d/%d converged, %d warm-started, worst %.0f us, x after %.1f s = %.3f m\n",
              cfg.horizon_s, converged, solves, warm, worst_warm_us, t, x(0));
  // Then nearly every solve converges and the fan has moved towards the target.
  EXPECT_GE(converged, solves - 2);
  EXPECT_GT(x(0), -6.0 + 0.1);
}

INSTANTIATE_TEST_SUITE_P(PaperHorizons, HoverMpcHorizonTest,
                         ::testing::Values(1.5, 2.0, 3.0, 4.0, 6.0));

// max |J - J_numeric| relative to max |J| over all rows (a matrix tolerance: entrywise
// relative errors of ~1e-16 entries are noise).
double JacobianError(const ceres::GradientChecker::ProbeResults& r) {
  return (r.jacobians[0] - r.numeric_jacobians[0]).cwiseAbs().maxCoeff() /
         r.jacobians[0].cwiseAbs().maxCoeff();
}

// The solver's cost function (residuals and Jacobian) against central differences at v.
ceres::GradientChecker::ProbeResults Probe(const ntg::NtgSolver& solver, const Eigen::VectorXd& v) {
  const double* params[] = {v.data()};
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-4;  // RIDDERS; stay clear of AL kinks
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&solver.cost_function(), no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params, 1e-5, &results);
  return results;
}

TEST(HoverMpcTest, GradientCheckerAcceptsTheJacobian) {
  // Given the hover MPC residuals at a forward-flight guess (V well above the smoothing
  // speed of the aero model) with lambda = 0, mu = 10 (no AL row near its kink).
  HoverMpcConfig cfg;
  HoverMpc planner(cfg);
  ntg::NtgSolver& solver = planner.solver();
  ASSERT_TRUE(solver.SetInitialValues(0, {-6.0, 1.5, 0.2}));
  ASSERT_TRUE(solver.SetInitialValues(1, {0.3, -0.4, 0.1}));
  ASSERT_TRUE(solver.SetInitialValues(2, {1.2, 0.2}));
  const int n = cfg.spline.NumCoefficients();
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(n, -6, 0);
  Eigen::VectorXd z = Eigen::VectorXd::LinSpaced(n, 0.3, -0.9);
  Eigen::VectorXd th = Eigen::VectorXd::LinSpaced(n, 1.2, 1.7);
  for (int i = 0; i < n; ++i) {
    x(i) += 0.1 * std::sin(1.0 + i);
    z(i) += 0.05 * std::cos(2.0 * i);
  }
  ASSERT_TRUE(solver.SetGuess({x, z, th}));
  solver.ResetMultipliers();
  const Eigen::VectorXd v = solver.variables();
  const ceres::GradientChecker::ProbeResults results = Probe(solver, v);
  // Then the analytic Jacobian (chain rule through the basis + autodiff) matches the
  // central differences.
  EXPECT_LT(JacobianError(results), 1e-7) << results.error_log;
}

TEST(HoverMpcTest, GradientCheckerAtASaturatedSolution) {
  // Given a solution with F_Xb on its bound (T = 1.5 s from a 6 m offset), probed off
  // the optimum with lambda = 0, mu = 10.
  HoverMpcConfig cfg;
  cfg.horizon_s = 1.5;
  HoverMpc planner(cfg);
  const PlannerSolution s = planner.Solve(0.0, Hover(-6.0, 0.0), model::InputVector(4.0, 0.0), {});
  ASSERT_TRUE(s.ok()) << s.message;
  ntg::NtgSolver& solver = planner.solver();
  solver.ResetMultipliers();
  Eigen::VectorXd v = solver.variables();
  for (int i = 0; i < v.size(); ++i) v(i) += 1e-2 * std::sin(1.0 + i);
  const ceres::GradientChecker::ProbeResults results = Probe(solver, v);
  EXPECT_LT(JacobianError(results), 1e-6) << results.error_log;
}

TEST(HoverMpcTest, NonFiniteStateIsReportedNotThrown) {
  HoverMpc planner(HoverMpcConfig{});
  model::StateVector x = Hover(0, 0);
  x(3) = std::nan("");
  const PlannerSolution s = planner.Solve(0.0, x, model::InputVector(4.0, 0.0), {});
  EXPECT_EQ(s.status, ntg::NtgStatus::kInvalidInput);
}

TEST(HoverMpcTest, BadConfigThrowsAtConstruction) {
  HoverMpcConfig cfg;
  cfg.fxb_max_n = 3.0;  // below hover thrust
  EXPECT_THROW(HoverMpc{cfg}, std::invalid_argument);
}

// The deployed sizing (deploy/planner.pbtxt).
HoverMpcConfig Deployed() {
  HoverMpcConfig cfg;
  cfg.num_breakpoints = 16;
  cfg.spline.intervals = 8;
  cfg.max_z_excursion_m = 0.7;
  cfg.fzb_min_n = -3.0;
  cfg.fzb_max_n = 3.0;
  return cfg;
}

TEST(HoverMpcTest, InputBoundsHoldBetweenBreakpointsWithIntermediatePoints) {
  // Given the 6 m cold solve, whose F_Xb rides its 9 N bound
  for (int points : {0, 3}) {
    HoverMpcConfig cfg = Deployed();
    cfg.intermediate_points = points;
    HoverMpc mpc(cfg);
    const PlannerSolution s = mpc.Solve(0.0, Hover(-6.0, 0.0), model::InputVector(4.0, 0.0), {});
    ASSERT_TRUE(s.ok()) << s.message;
    const PlanCheck check = CheckPlan(cfg, s.trajectory);
    std::printf("%d intermediate points: inputs outside their bounds by %.3f N at most\n", points,
                check.worst_input_excess_n);
    // Then without points between breakpoints it leaves them by more than 0.05 N, with 3
    // it stays within 0.05 N of them
    if (points == 0) {
      EXPECT_GT(check.worst_input_excess_n, 0.05);
    } else {
      EXPECT_LE(check.worst_input_excess_n, 0.05);
    }
  }
}

// The deployed planner's cold plan from 6 m, with no region, and its point at time t_s.
struct FreePlan {
  HoverMpcConfig cfg = Deployed();
  model::StateVector x0 = Hover(-6.0, 0.0);
  model::InputVector u0{4.0, 0.0};
  PlannerSolution plan;
  explicit FreePlan(double t_s) {
    cfg.intermediate_points = 3;
    plan = HoverMpc(cfg).Solve(0.0, x0, u0, {});
    at = model::EvaluateDuctedFanTrajectory(cfg.params, plan.trajectory, t_s);
  }
  model::DesiredPoint at;
};

TEST(HoverMpcTest, AKeepOutCircleOnThePathIsGoneAround) {
  // Given the 6 m cold plan, and a 0.3 m circle centred on it half way through
  FreePlan free(0.5 * Deployed().horizon_s);
  ASSERT_TRUE(free.plan.ok()) << free.plan.message;
  HoverMpcConfig& cfg = free.cfg;
  const PlannerSolution& free_plan = free.plan;
  const model::StateVector& x0 = free.x0;
  const model::InputVector& u0 = free.u0;
  const model::DesiredPoint& mid = free.at;
  cfg.circles = {{mid.state(model::kX), mid.state(model::kZ), 0.3}};
  ASSERT_FALSE(CheckPlan(cfg, free_plan.trajectory).ok);
  // When solved with the circle
  HoverMpc mpc(cfg);
  const PlannerSolution s = mpc.Solve(0.0, x0, u0, {});
  ASSERT_TRUE(s.ok()) << s.message;
  const PlanCheck check = CheckPlan(cfg, s.trajectory);
  std::printf("circle at (%.2f, %.2f) m: the plan's clearance %.3f m\n", mid.state(model::kX),
              mid.state(model::kZ), check.min_clearance_m);
  // Then the plan never enters it, on the fine grid too
  EXPECT_TRUE(check.ok) << check.reason;
  EXPECT_GE(check.min_clearance_m, 0.0);
}

TEST(HoverMpcTest, AnAltitudeFloorAndABoxHold) {
  FreePlan free(0.4 * Deployed().horizon_s);
  ASSERT_TRUE(free.plan.ok()) << free.plan.message;
  HoverMpcConfig& cfg = free.cfg;
  const double x = free.at.state(model::kX), z = free.at.state(model::kZ);
  cfg.boxes = {{x - 0.2, x + 0.2, z - 0.2, z + 0.2}};
  cfg.z_floor_m = 0.5;
  ASSERT_FALSE(CheckPlan(cfg, free.plan.trajectory).ok);
  const PlannerSolution s = HoverMpc(cfg).Solve(0.0, free.x0, free.u0, {});
  ASSERT_TRUE(s.ok()) << s.message;
  const PlanCheck check = CheckPlan(cfg, s.trajectory);
  EXPECT_TRUE(check.ok) << check.reason;
}

TEST(PlanCheckTest, APlanCuttingACornerBetweenBreakpointsIsRefused) {
  // Given a plan that is a straight line through a box, and a box that the breakpoints
  // would miss: CheckPlan evaluates the fine grid
  HoverMpcConfig cfg = Deployed();
  HoverMpc mpc(cfg);
  const PlannerSolution s = mpc.Solve(0.0, Hover(-6.0, 0.0), model::InputVector(4.0, 0.0), {});
  ASSERT_TRUE(s.ok());
  const double t = 0.5 * cfg.horizon_s / (cfg.num_breakpoints - 1);  // between t_0 and t_1
  const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, t);
  const double x = d.state(model::kX), z = d.state(model::kZ);
  cfg.boxes = {{x - 0.01, x + 0.01, z - 0.01, z + 0.01}};
  const PlanCheck check = CheckPlan(cfg, s.trajectory);
  EXPECT_FALSE(check.ok);
  EXPECT_NE(check.reason.find("enters a keep-out region"), std::string::npos) << check.reason;
  // And a bound that the plan's F_Xb exceeds is named
  cfg.boxes.clear();
  cfg.fxb_max_n = 5.0;
  const PlanCheck bound = CheckPlan(cfg, s.trajectory);
  EXPECT_FALSE(bound.ok);
  EXPECT_NE(bound.reason.find("F_Xb leaves its bounds"), std::string::npos) << bound.reason;
}

}  // namespace
}  // namespace harrier::planner
