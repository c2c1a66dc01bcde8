// The collocation evaluator's derivative structure, checked on the product's problems: the
// hover MPC (the SQP's every warm solve) and the minimum-time problem.
#include "../src/evaluator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "harrier/examples/min_time.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::ntg {
namespace {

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

TEST(EvaluatorTest, NonlinearFlatMasksAreExact) {
  // Given the hover MPC's point functions (with the linear z row) and the minimum-time
  // problem's.
  planner::HoverMpcConfig cfg;
  cfg.max_z_excursion_m = 1.0;
  const planner::HoverClf clf = planner::ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  ExpectNonlinearFlatMasksExact(planner::MakeHoverMpcProblem(cfg, clf));
  ExpectNonlinearFlatMasksExact(examples::MakeMinTimeProblem(examples::MinTimeConfig{}));
  // And the environment rows (altitude, circle, box) of a target away from the origin
  cfg.z_floor_m = 0.8;
  cfg.z_ceiling_m = -0.8;
  cfg.circles = {{-3.0, 0.1, 0.3}};
  cfg.boxes = {{-2.0, -1.5, -0.4, 0.2}};
  const auto target = std::make_shared<planner::HoverTarget>(planner::HoverTarget{0.5, -0.1});
  ExpectNonlinearFlatMasksExact(planner::MakeHoverMpcProblem(cfg, clf, target));
}

TEST(EvaluatorTest, RowsBetweenBreakpointsAreAddedForAlsoBetweenConstraintsOnly) {
  // Given the hover MPC with 16 breakpoints: 1 dynamics row and 2 input rows per breakpoint
  planner::HoverMpcConfig cfg;
  cfg.num_breakpoints = 16;
  const planner::HoverClf clf = planner::ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  const NtgEvaluator plain(planner::MakeHoverMpcProblem(cfg, clf));
  EXPECT_EQ(plain.NumConstraintRows(), 16 * 3);
  // When 3 points are added between neighbouring breakpoints
  cfg.intermediate_points = 3;
  const NtgEvaluator dense(planner::MakeHoverMpcProblem(cfg, clf));
  // Then only the input rows (also_between) appear there, and no cost term
  EXPECT_EQ(dense.NumConstraintRows(), 16 * 3 + 15 * 3 * 2);
  EXPECT_EQ(dense.NumCostResiduals(), plain.NumCostResiduals());
}

TEST(EvaluatorTest, LagrangianCurvatureMatchesDifferencedGradient) {
  // Given the hover MPC's evaluator (raw constraint rows, as the SQP uses it) at a
  // forward-flight point and multipliers of both signs on every row.
  planner::HoverMpcConfig cfg;
  const planner::HoverClf clf = planner::ComputeHoverClf(cfg.params, cfg.q_diag, cfg.r_diag, cfg.clf_gamma);
  ASSERT_TRUE(clf.ok) << clf.message;
  NtgEvaluator e(planner::MakeHoverMpcProblem(cfg, clf));
  ASSERT_TRUE(e.SetInitialValues(0, {-6.0, 1.5, 0.2}));
  ASSERT_TRUE(e.SetInitialValues(1, {0.3, -0.4, 0.1}));
  ASSERT_TRUE(e.SetInitialValues(2, {1.2, 0.2}));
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

}  // namespace
}  // namespace harrier::ntg
