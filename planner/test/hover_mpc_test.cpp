#include "harrier/planner/hover_mpc.hpp"

#include <cstdio>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/ducted_fan_flat.hpp"
#include "harrier/planner/min_time.hpp"
#include "../src/ntg_evaluator.hpp"

namespace harrier::planner {
namespace {

model::StateVector Hover(double x, double z) {
  model::StateVector q;
  q << x, z, M_PI / 2, 0, 0, 0;
  return q;
}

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
  DuctedFanFromFlat(p, z, x, uu, &phi);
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
  RecedingHorizonPlanner planner(cfg);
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
        const DesiredPoint d = EvaluateDuctedFanTrajectory(
            cfg.params, s.trajectory, cfg.horizon_s * i / (cfg.num_breakpoints - 1));
        EXPECT_LE(d.input(0), cfg.fxb_max_n + 1e-6);
        EXPECT_GE(d.input(0), cfg.fxb_min_n - 1e-6);
        EXPECT_NEAR(d.dynamics_residual_n_m, 0.0, 1e-6);
      }
      const DesiredPoint d0 = EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, 0.0);
      EXPECT_LT((d0.state - x).norm(), 1e-9);
      EXPECT_LT((d0.input - u_prev).norm(), 1e-9);  // the initial-input tie
    }
    // The plant follows the trajectory's feedforward for dt (RK4, 1 ms steps).
    for (int m = 0; m < 50; ++m) {
      const double tau = m * 1e-3;
      const model::InputVector u = EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, tau + 5e-4).input;
      const model::StateVector k1 = plant.Derivative(x, u);
      const model::StateVector k2 = plant.Derivative(x + 5e-4 * k1, u);
      const model::StateVector k3 = plant.Derivative(x + 5e-4 * k2, u);
      const model::StateVector k4 = plant.Derivative(x + 1e-3 * k3, u);
      x += 1e-3 / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    u_prev = EvaluateDuctedFanTrajectory(cfg.params, s.trajectory, dt).input;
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

// Every clear bit of each function's NonlinearFlatMask: moving that entry far leaves the
// Jacobian (d/dZ and d/dT) unchanged. And some set bit is seen to move it.
void ExpectNonlinearFlatMasksExact(const OcpProblem& p) {
  std::vector<const PointFunction*> functions{p.integrated_cost.get(), p.final_cost.get()};
  for (const PointConstraint& c : p.trajectory_constraints) functions.push_back(c.function.get());
  for (const PointFunction* f : functions) {
    if (f == nullptr) continue;
    const int nf = f->NumFlat(), nv = f->NumValues();
    const uint64_t mask = f->NonlinearFlatMask();
    int nonlinear_seen = 0;
    for (int trial = 0; trial < 3; ++trial) {
      Eigen::VectorXd z(nf);
      for (int i = 0; i < nf; ++i) z(i) = 0.8 * std::sin(1.7 * i + 2.3 * trial + 0.5);
      z(6) += M_PI / 2;  // theta near hover
      std::vector<double> values(nv), jac(nv * (nf + 1)), values_k(nv), jac_k(nv * (nf + 1));
      ASSERT_TRUE(f->Evaluate(z.data(), 3.0, values.data(), jac.data()));
      for (int k = 0; k < nf; ++k) {
        // When entry k moves far.
        Eigen::VectorXd zk = z;
        zk(k) += 0.37;
        ASSERT_TRUE(f->Evaluate(zk.data(), 3.0, values_k.data(), jac_k.data()));
        double change = 0.0;
        for (size_t e = 0; e < jac.size(); ++e) change = std::max(change, std::abs(jac_k[e] - jac[e]));
        // Then the Jacobian stays where the bit is clear.
        if (!((mask >> k) & 1u)) {
          EXPECT_LE(change, 1e-12) << "entry " << k << " is declared affine";
        } else if (change > 1e-6) {
          ++nonlinear_seen;
        }
      }
    }
    if (mask != 0) {
      EXPECT_GT(nonlinear_seen, 0) << "a mask with bits set, but no set bit moved the Jacobian";
    }
  }
}

TEST(HoverMpcTest, NonlinearFlatMasksAreExact) {
  // Given the hover MPC's point functions (with the linear z row) and the minimum-time
  // problem's.
  HoverMpcConfig cfg;
  cfg.max_z_excursion_m = 1.0;
  const HoverClf clf = ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  ExpectNonlinearFlatMasksExact(MakeHoverMpcProblem(cfg, clf));
  ExpectNonlinearFlatMasksExact(MakeMinTimeProblem(MinTimeConfig{}));
}

TEST(HoverMpcTest, LagrangianCurvatureMatchesDifferencedGradient) {
  // Given the hover MPC's evaluator (raw constraint rows, as the SQP uses it) at a
  // forward-flight point and multipliers of both signs on every row.
  HoverMpcConfig cfg;
  const HoverClf clf = ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  NtgEvaluator e(MakeHoverMpcProblem(cfg, clf));
  ASSERT_TRUE(e.SetInitialValues(0, {-6.0, 1.5, 0.2}));
  ASSERT_TRUE(e.SetInitialValues(1, {0.3, -0.4, 0.1}));
  ASSERT_TRUE(e.SetInitialValues(2, {1.2, 0.2}));
  e.raw_constraints = true;
  const int n = e.NumVariables(), m = e.NumResiduals(), m_r = e.NumCostResiduals();
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = 0.4 * std::sin(0.9 * i + 0.3) - (i % 3 == 0 ? 3.0 : 0.0);
  Eigen::VectorXd lambda(e.NumConstraintRows());
  for (int k = 0; k < lambda.size(); ++k) lambda(k) = 2.0 * std::cos(1.1 * k + 0.2);
  // When its curvature S is computed, and the Hessian of 1/2 |r_cost|^2 + lambda'g by central
  // differences of the exact gradient J_r'r + G'lambda, less the Gauss-Newton part J_r'J_r.
  Eigen::MatrixXd s;
  ASSERT_TRUE(e.LagrangianCurvature(v.data(), lambda, &s));
  auto gradient = [&](const Eigen::VectorXd& at, Eigen::MatrixXd* jac_out) {
    Eigen::VectorXd r(m);
    Eigen::MatrixXd jac(m, n);
    EXPECT_TRUE(e.EvaluateColMajor(at.data(), r.data(), jac.data()));
    if (jac_out != nullptr) *jac_out = jac;
    return Eigen::VectorXd(jac.topRows(m_r).transpose() * r.head(m_r) +
                           jac.bottomRows(m - m_r).transpose() * lambda);
  };
  Eigen::MatrixXd jac0;
  gradient(v, &jac0);
  Eigen::MatrixXd hessian(n, n);
  const double step = 1e-5;
  for (int b = 0; b < n; ++b) {
    Eigen::VectorXd vp = v, vm = v;
    vp(b) += step;
    vm(b) -= step;
    hessian.col(b) = (gradient(vp, nullptr) - gradient(vm, nullptr)) / (2 * step);
  }
  const Eigen::MatrixXd reference =
      hessian - jac0.topRows(m_r).transpose() * jac0.topRows(m_r);
  // Then they agree entry by entry, to the differencing's accuracy.
  const double scale = std::max(1.0, reference.cwiseAbs().maxCoeff());
  EXPECT_GT(scale, 10.0);  // the point is well off linear
  EXPECT_LT((s - reference).cwiseAbs().maxCoeff(), 1e-5 * scale)
      << "max |S| " << s.cwiseAbs().maxCoeff() << ", max |reference| " << scale;
}

TEST(HoverMpcTest, GradientCheckerAcceptsTheJacobian) {
  // Given the hover MPC residuals at a forward-flight guess (V well above the smoothing
  // speed of the aero model) with lambda = 0, mu = 10 (no AL row near its kink).
  HoverMpcConfig cfg;
  RecedingHorizonPlanner planner(cfg);
  NtgSolver& solver = planner.solver();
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
  const double* params[] = {v.data()};
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-4;  // RIDDERS; stay clear of AL kinks
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&solver.cost_function(), no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params, 1e-5, &results);
  // Then the analytic Jacobian (chain rule through the basis + autodiff) matches the
  // central differences.
  EXPECT_LT(JacobianError(results), 1e-7) << results.error_log;
}

TEST(HoverMpcTest, GradientCheckerAtASaturatedSolution) {
  // Given a solution with F_Xb on its bound (T = 1.5 s from a 6 m offset), probed off
  // the optimum with lambda = 0, mu = 10.
  HoverMpcConfig cfg;
  cfg.horizon_s = 1.5;
  RecedingHorizonPlanner planner(cfg);
  const PlannerSolution s = planner.Solve(0.0, Hover(-6.0, 0.0), model::InputVector(4.0, 0.0), {});
  ASSERT_TRUE(s.ok()) << s.message;
  NtgSolver& solver = planner.solver();
  solver.ResetMultipliers();
  Eigen::VectorXd v = solver.variables();
  for (int i = 0; i < v.size(); ++i) v(i) += 1e-2 * std::sin(1.0 + i);
  const double* params[] = {v.data()};
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-4;  // RIDDERS; stay clear of AL kinks
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&solver.cost_function(), no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params, 1e-5, &results);
  EXPECT_LT(JacobianError(results), 1e-6) << results.error_log;
}

TEST(HoverMpcTest, NonFiniteStateIsReportedNotThrown) {
  RecedingHorizonPlanner planner(HoverMpcConfig{});
  model::StateVector x = Hover(0, 0);
  x(3) = std::nan("");
  const PlannerSolution s = planner.Solve(0.0, x, model::InputVector(4.0, 0.0), {});
  EXPECT_EQ(s.status, NtgStatus::kInvalidInput);
}

TEST(HoverMpcTest, BadConfigThrowsAtConstruction) {
  HoverMpcConfig cfg;
  cfg.fxb_max_n = 3.0;  // below hover thrust
  EXPECT_THROW(RecedingHorizonPlanner{cfg}, std::invalid_argument);
}

}  // namespace
}  // namespace harrier::planner
