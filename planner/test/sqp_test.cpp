// The dense QP of the SQP back end (src/sqp.hpp) and the SQP against the AL back end.
#include "../src/sqp.hpp"

#include <gtest/gtest.h>

#include "harrier/planner/hover_mpc.hpp"
#include "harrier/planner/pvtol_flat.hpp"

namespace harrier::planner {
namespace {

TEST(DenseQpTest, MatchesTheKktSolutionOfASmallQp) {
  // Given min 1/2|x|^2 - (1, 2, 3)'x s.t. x0 + x1 + x2 = 1, x2 <= 0.2 (as -x2 >= -0.2).
  const Eigen::MatrixXd h = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::Vector3d q(-1, -2, -3);
  const Eigen::MatrixXd a_eq = Eigen::RowVector3d(1, 1, 1);
  const Eigen::VectorXd b_eq = Eigen::VectorXd::Constant(1, 1.0);
  const Eigen::MatrixXd a_in = Eigen::RowVector3d(0, 0, -1);
  const Eigen::VectorXd b_in = Eigen::VectorXd::Constant(1, -0.2);
  std::vector<int> active;
  // When solved cold.
  const DenseQpResult r = SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active);
  // Then x2 sits on its bound, x0, x1 split the rest (x1 - x0 = 1), and the KKT conditions hold.
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.x(2), 0.2, 1e-12);
  EXPECT_NEAR(r.x(0), -0.1, 1e-12);
  EXPECT_NEAR(r.x(1), 0.9, 1e-12);
  ASSERT_EQ(active.size(), 1u);
  EXPECT_GE(r.u_in(0), 0.0);
  const Eigen::Vector3d stationarity =
      h * r.x + q - a_eq.transpose() * r.u_eq - a_in.transpose() * r.u_in;
  EXPECT_LT(stationarity.cwiseAbs().maxCoeff(), 1e-12);
  // And a warm start from that active set needs no active-set change.
  const DenseQpResult w = SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active);
  ASSERT_TRUE(w.ok);
  EXPECT_EQ(w.iterations, 0);
  EXPECT_LT((w.x - r.x).norm(), 1e-12);
}

TEST(DenseQpTest, InfeasibleQpIsReportedAndElasticModeSolvesIt) {
  // x >= 1 and -x >= 0 (x <= 0) cannot both hold.
  const Eigen::MatrixXd h = Eigen::MatrixXd::Identity(1, 1);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
  const Eigen::MatrixXd a_eq(0, 1);
  const Eigen::VectorXd b_eq(0);
  Eigen::MatrixXd a_in(2, 1);
  a_in << 1, -1;
  const Eigen::Vector2d b_in(1, 0);
  std::vector<int> active;
  EXPECT_FALSE(SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active).ok);
  const DenseQpResult e = SolveElasticQp(h, q, a_eq, b_eq, a_in, b_in, 1e3, &active);
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.slack_l1, 1.0, 1e-6);  // the violation is shared, not removed
}

TEST(SqpBackendTest, HoverMpcReachesTheAugmentedLagrangianOptimum) {
  // Given the hover MPC (T = 3 s) from a 6 m offset, solved cold by both back ends.
  HoverMpcConfig sqp_cfg;
  HoverMpcConfig al_cfg;
  al_cfg.solver.backend = NtgBackend::kTinySolver;
  RecedingHorizonPlanner sqp(sqp_cfg);
  RecedingHorizonPlanner al(al_cfg);
  model::StateVector x0;
  x0 << -6.0, 0.0, M_PI / 2, 0.0, 0.0, 0.0;
  const model::InputVector u0(sqp_cfg.params.mg_eff_n, 0.0);
  const PlannerSolution a = sqp.Solve(0.0, x0, u0, {});
  const PlannerSolution b = al.Solve(0.0, x0, u0, {});
  // Then both converge to the same cost, and the SQP meets the tolerance.
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_NEAR(a.cost, b.cost, 1e-5 * b.cost);
  EXPECT_LE(a.max_violation, sqp_cfg.solver.constraint_tolerance);
}

TEST(SqpBackendTest, PureSqpWithoutFallbackConvergesOnPvtol) {
  // The PVTOL point-to-point problem without the AL warm-up or fallback.
  PvtolPointToPointConfig cfg;
  NtgOptions o;
  o.sqp_cold_start_al_tolerance = 0.0;
  o.sqp_fallback = false;
  NtgSolver solver(MakePvtolPointToPoint(cfg), o);
  ASSERT_TRUE(solver.SetGuess(PvtolLinearGuess(cfg)));
  const NtgResult r = solver.Solve();
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.cost, 5.632241, 1e-5);
}

}  // namespace
}  // namespace harrier::planner
