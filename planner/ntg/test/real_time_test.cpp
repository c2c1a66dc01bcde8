// Real-time iterations (NtgSolver::PrepareRealTimeIteration / FeedbackRealTimeIteration)
// on the hover MPC: the Jacobian in the initial values, convergence of repeated
// iterations, and the calls that discard a preparation.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "../src/evaluator.hpp"
#include "harrier/examples/min_time.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::ntg {
namespace {

// The hover MPC at a 1 m offset, its initial values set, and a converged warm solution.
struct HoverRti {
  planner::HoverMpcConfig cfg;
  std::unique_ptr<NtgSolver> solver;
  std::vector<std::vector<double>> initial{{-1.0, 0.0, 0.0}, {0.2, 0.0, 0.0}, {M_PI / 2, 0.0}};
  HoverRti() {
    const planner::HoverClf clf = planner::ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
    solver = std::make_unique<NtgSolver>(planner::MakeHoverMpcProblem(cfg, clf), cfg.solver);
    for (int j = 0; j < 3; ++j) solver->SetInitialValues(j, initial[j]);
    const int n = cfg.spline.NumCoefficients();
    solver->SetGuess({Eigen::VectorXd::LinSpaced(n, -1.0, 0.0), Eigen::VectorXd::LinSpaced(n, 0.2, 0.0),
                      Eigen::VectorXd::Constant(n, M_PI / 2)});
  }
};

TEST(RealTimeIterationTest, TheInitialValueJacobianMatchesDifferences) {
  // Given the hover MPC's evaluator (raw rows) at a point off the solution
  HoverRti h;
  NtgEvaluator e(planner::MakeHoverMpcProblem(
      h.cfg, planner::ComputeHoverClf(h.cfg.params, h.cfg.q_diag, h.cfg.r_diag, h.cfg.clf_gamma)));
  for (int j = 0; j < 3; ++j) ASSERT_TRUE(e.SetInitialValues(j, h.initial[j]));
  const int m = e.NumResiduals(), n = e.NumVariables(), nx = e.NumInitialValues();
  ASSERT_EQ(nx, 8);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = 0.3 * std::sin(1.3 * i) + (i >= 2 * n / 3 ? M_PI / 2 : 0.0);
  Eigen::VectorXd r(m);
  Eigen::MatrixXd jac(m, n), jx(m, nx);
  ASSERT_TRUE(e.EvaluateColMajor(v.data(), r.data(), jac.data(), jx.data()));
  // When each initial value is moved by +-h, then the residuals move as the Jacobian says
  const Eigen::VectorXd x0 = e.InitialValues();
  double worst = 0.0;
  for (int c = 0; c < nx; ++c) {
    Eigen::VectorXd rp(m), rm(m);
    for (const double sign : {1.0, -1.0}) {
      Eigen::VectorXd x = x0;
      x(c) += sign * 1e-6;
      int k = 0;
      for (int j = 0; j < 3; ++j) {
        std::vector<double> values(h.initial[j].size());
        for (double& value : values) value = x(k++);
        ASSERT_TRUE(e.SetInitialValues(j, values));
      }
      ASSERT_TRUE(e.EvaluateColMajor(v.data(), sign > 0 ? rp.data() : rm.data(), nullptr));
    }
    worst = std::max(worst, ((rp - rm) / 2e-6 - jx.col(c)).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(jx.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_LT(worst, 1e-5 * (1.0 + jx.cwiseAbs().maxCoeff()));
}

TEST(RealTimeIterationTest, RepeatedIterationsAtOneStateReachTheConvergedSolution) {
  // Given the hover MPC solved to convergence from a 1 m offset, and a copy of the problem
  HoverRti full;
  const NtgResult reference = full.solver->Solve();
  ASSERT_TRUE(reference.ok()) << reference.message;
  HoverRti rti;
  ASSERT_TRUE(rti.solver->Solve().ok());
  // When the state moves 2 cm and real-time iterations alone follow it
  full.initial[0][0] = rti.initial[0][0] = -0.98;
  for (int j = 0; j < 3; ++j) full.solver->SetInitialValues(j, full.initial[j]);
  const NtgResult moved = full.solver->Solve();
  ASSERT_TRUE(moved.ok()) << moved.message;
  double cost = 0.0, violation = 0.0;
  std::vector<double> violations;
  for (int it = 0; it < 6; ++it) {
    const NtgSolver::RealTimePreparation prep = rti.solver->PrepareRealTimeIteration();
    ASSERT_EQ(prep.status, NtgStatus::kConverged) << prep.message;
    const NtgResult r = rti.solver->FeedbackRealTimeIteration(rti.initial);
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_TRUE(rti.solver->Measure(&cost, &violation));
    violations.push_back(violation);
  }
  // Then the first iteration already meets the rows to first order, and the iterations
  // converge to the full solve's cost and plan
  EXPECT_LT(violations.front(), 1e-2);
  EXPECT_LT(violations.back(), 1e-8);
  EXPECT_NEAR(cost, moved.cost, 1e-6 * moved.cost);
  EXPECT_LT((rti.solver->variables() - full.solver->variables()).lpNorm<Eigen::Infinity>(), 1e-5);
}

TEST(RealTimeIterationTest, AFeedbackNeedsAFreshPreparationAndAFixedHorizon) {
  // Given a prepared iteration that another call discarded, then its feedback is refused
  HoverRti h;
  ASSERT_TRUE(h.solver->Solve().ok());
  ASSERT_EQ(h.solver->PrepareRealTimeIteration().status, NtgStatus::kConverged);
  h.solver->ShiftGuess(0.01);
  const Eigen::VectorXd before = h.solver->variables();
  EXPECT_EQ(h.solver->FeedbackRealTimeIteration(h.initial).status, NtgStatus::kInvalidInput);
  EXPECT_EQ(h.solver->variables(), before);
  // And initial values of the wrong size are refused
  ASSERT_EQ(h.solver->PrepareRealTimeIteration().status, NtgStatus::kConverged);
  EXPECT_EQ(h.solver->FeedbackRealTimeIteration({{0.0}, {0.0}, {0.0}}).status, NtgStatus::kInvalidInput);
  // And a free final time cannot be prepared
  NtgSolver min_time(examples::MakeMinTimeProblem(examples::MinTimeConfig{}));
  EXPECT_EQ(min_time.PrepareRealTimeIteration().status, NtgStatus::kInvalidInput);
}

}  // namespace
}  // namespace harrier::ntg
