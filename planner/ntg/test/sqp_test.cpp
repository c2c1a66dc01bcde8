// The dense QP of the SQP back end (src/sqp.hpp) and the SQP against the AL back end.
#include "../src/sqp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "harrier/examples/min_time.hpp"
#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::ntg {
namespace {

// min 1/2|x|^2 - (1, 2, 3)'x s.t. x0 + x1 + x2 = 1, x2 <= 0.2 (as -x2 >= -0.2).
struct SmallQp {
  const Eigen::MatrixXd h = Eigen::MatrixXd::Identity(3, 3);
  const Eigen::VectorXd q = Eigen::Vector3d(-1, -2, -3);
  const Eigen::MatrixXd a_eq = Eigen::RowVector3d(1, 1, 1);
  const Eigen::VectorXd b_eq = Eigen::VectorXd::Constant(1, 1.0);
  const Eigen::MatrixXd a_in = Eigen::RowVector3d(0, 0, -1);
  const Eigen::VectorXd b_in = Eigen::VectorXd::Constant(1, -0.2);
};

TEST(DenseQpTest, MatchesTheKktSolutionOfASmallQp) {
  // Given the small QP
  const SmallQp p;
  const auto& [h, q, a_eq, b_eq, a_in, b_in] = p;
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

TEST(DenseQpTest, ManyInfeasibleRowsShareOneSlack) {
  // x >= 1, x <= 0 and x >= 0.5: three rows on one variable, more than twice the
  // variables, so the elastic mode has one slack for all rows
  const Eigen::MatrixXd h = Eigen::MatrixXd::Identity(1, 1);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
  const Eigen::MatrixXd a_eq(0, 1);
  const Eigen::VectorXd b_eq(0);
  const Eigen::MatrixXd a_in = Eigen::Vector3d(1, -1, 1);
  const Eigen::Vector3d b_in(1, 0, 0.5);
  std::vector<int> active;
  ASSERT_FALSE(SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active).ok);
  // When solved elastic, then the largest violation is the least possible (x = 0.5: 0.5 on
  // the first two rows) and slack_l1 is the rows' total violation there
  const DenseQpResult e = SolveElasticQp(h, q, a_eq, b_eq, a_in, b_in, 1e3, &active);
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.x(0), 0.5, 1e-6);
  EXPECT_NEAR(e.slack_l1, 1.0, 1e-6);
}

TEST(DenseQpTest, StopsAtItsDeadline) {
  // Given the small QP, which needs one active-set change, and a deadline passed
  const SmallQp p;
  const auto& [h, q, a_eq, b_eq, a_in, b_in] = p;
  std::vector<int> active;
  const auto past = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  // Then it gives up and says why, in the elastic mode too
  const DenseQpResult r = SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active, past);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.timed_out);
  const DenseQpResult e = SolveElasticQp(h, q, a_eq, b_eq, a_in, b_in, 1e3, &active, past);
  EXPECT_FALSE(e.ok);
  EXPECT_TRUE(e.timed_out);
  // And without a deadline it solves
  active.clear();
  EXPECT_TRUE(SolveDenseQp(h, q, a_eq, b_eq, a_in, b_in, &active).ok);
}

TEST(SqpBackendTest, HoverMpcReachesTheAugmentedLagrangianOptimum) {
  // Given the hover MPC (T = 3 s) from a 6 m offset, solved cold by both back ends.
  planner::HoverMpcConfig sqp_cfg;
  planner::HoverMpcConfig al_cfg;
  al_cfg.solver.backend = NtgBackend::kTinySolver;
  planner::HoverMpc sqp(sqp_cfg);
  planner::HoverMpc al(al_cfg);
  model::StateVector x0;
  x0 << -6.0, 0.0, M_PI / 2, 0.0, 0.0, 0.0;
  const model::InputVector u0(sqp_cfg.params.mg_eff_n, 0.0);
  const planner::PlannerSolution a = sqp.Solve(0.0, x0, u0, {});
  const planner::PlannerSolution b = al.Solve(0.0, x0, u0, {});
  // Then both converge to the same cost, and the SQP meets the tolerance.
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_NEAR(a.cost, b.cost, 1e-5 * b.cost);
  EXPECT_LE(a.max_violation, sqp_cfg.solver.constraint_tolerance);
}

TEST(SqpBackendTest, PureSqpWithoutFallbackConvergesOnPvtol) {
  // The PVTOL point-to-point problem without the AL warm-up or fallback.
  examples::PvtolPointToPointConfig cfg;
  NtgOptions o;
  o.sqp_cold_start_al_tolerance = 0.0;
  o.sqp_fallback = false;
  NtgSolver solver(examples::MakePvtolPointToPoint(cfg), o);
  ASSERT_TRUE(solver.SetGuess(examples::PvtolLinearGuess(cfg)));
  const NtgResult r = solver.Solve();
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(r.cost, 5.632241, 1e-5);
}

class SolveTimeBudgetTest : public ::testing::TestWithParam<NtgBackend> {};

TEST_P(SolveTimeBudgetTest, ARunOutBudgetStopsTheSolveWithTheBestIterate) {
  // Given the minimum-time problem cold (about 10 ms of work without a budget).
  examples::MinTimeConfig cfg;
  NtgOptions o;
  o.backend = GetParam();
  NtgSolver solver(examples::MakeMinTimeProblem(cfg), o);
  ASSERT_TRUE(solver.SetGuess(examples::MinTimeLinearGuess(cfg)));
  // When it may take 1 us only.
  const NtgResult r = solver.Solve(1e-6);
  // Then it stops with kTimeLimit, a finite trajectory, and before a full solve's time
  // (the bound is generous: this machine stalls threads for ~100 ms).
  EXPECT_EQ(r.status, NtgStatus::kTimeLimit) << r.message;
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.message.find("time limit"), std::string::npos) << r.message;
  EXPECT_TRUE(std::isfinite(r.horizon_s));
  EXPECT_LT(r.solve_time_s, 0.5);
  // And the solver is still usable: without the budget it converges from there.
  const NtgResult full = solver.Solve(0.0);
  ASSERT_TRUE(full.ok()) << full.message;
  EXPECT_EQ(solver.options().max_solve_time_s, 0.0);  // the per-call budget did not stick
}

TEST_P(SolveTimeBudgetTest, AGenerousBudgetChangesNothing) {
  examples::MinTimeConfig cfg;
  NtgOptions unlimited;
  unlimited.backend = GetParam();
  NtgOptions budgeted = unlimited;
  budgeted.max_solve_time_s = 30.0;
  NtgSolver a(examples::MakeMinTimeProblem(cfg), unlimited);
  NtgSolver b(examples::MakeMinTimeProblem(cfg), budgeted);
  ASSERT_TRUE(a.SetGuess(examples::MinTimeLinearGuess(cfg)));
  ASSERT_TRUE(b.SetGuess(examples::MinTimeLinearGuess(cfg)));
  const NtgResult ra = a.Solve();
  const NtgResult rb = b.Solve();
  ASSERT_TRUE(ra.ok()) << ra.message;
  ASSERT_TRUE(rb.ok()) << rb.message;
  EXPECT_EQ(ra.outer_iterations, rb.outer_iterations);
  EXPECT_NEAR(ra.horizon_s, rb.horizon_s, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Backends, SolveTimeBudgetTest,
                         ::testing::Values(NtgBackend::kSqp, NtgBackend::kTinySolver,
                                           NtgBackend::kCeresProblem));

TEST(NtgOptionsTest, NegativeOrNonFiniteBudgetIsRefused) {
  NtgOptions o;
  o.max_solve_time_s = -1.0;
  EXPECT_NE(o.Validate().find("max_solve_time_s"), std::string::npos);
  o.max_solve_time_s = std::numeric_limits<double>::infinity();
  EXPECT_NE(o.Validate().find("max_solve_time_s"), std::string::npos);
  o.max_solve_time_s = 0.05;
  EXPECT_EQ(o.Validate(), "");
}

}  // namespace
}  // namespace harrier::ntg
