// The IPOPT collocation comparator (collocation.hpp) and its agreement with NTG.
#include "harrier/collocation/collocation.hpp"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../src/collocation_nlp.hpp"
#include "../src/collocation_second_order.hpp"
#include "harrier/examples/min_time.hpp"
#include "harrier/examples/van_der_pol.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::collocation {
namespace {

// 1/2 int_0^T (x1^2 + x2^2 + u^2) dt of the NTG spline by composite Simpson (2000 panels):
// the cost of the continuous trajectory, not the 20-point trapezoid the solver minimises.
double VanDerPolExactCost(const model::SplineTrajectory& traj) {
  const int panels = 2000;
  const double h = traj.horizon_s / panels;
  double sum = 0.0;
  for (int i = 0; i <= panels; ++i) {
    const Eigen::VectorXd z = traj.EvaluateFlat(i * h, {2});
    double x[2], u[1];
    examples::VanDerPolFromFlat(z.data(), x, u);
    const double l = 0.5 * (x[0] * x[0] + x[1] * x[1] + u[0] * u[0]);
    sum += l * ((i == 0 || i == panels) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0));
  }
  return sum * h / 3.0;
}

TEST(CollocationTest, SecondOrderJetMatchesDifferencedJetGradient) {
  // Given the ducted fan accelerations as a function of (theta, x', z', F_Xb, F_Zb).
  using H = internal::SecondOrderJet<5>;
  using J = ceres::Jet<double, 5>;
  const model::DuctedFanParams p;
  const double at[5] = {1.3, 0.7, -0.4, 5.0, 0.6};
  auto f = [&](auto* v) {
    using T = std::remove_reference_t<decltype(v[0])>;
    Eigen::Matrix<T, 6, 1> q;
    q << T(0.0), T(0.0), v[0], v[1], v[2], T(0.0);
    Eigen::Matrix<T, 2, 1> u;
    u << v[3], v[4];
    const Eigen::Matrix<T, 3, 1> a = model::DuctedFanAccelerations<T>(p, q, u);
    return a(0) * a(1) + a(2) / (1.0 + a(0) * a(0));
  };
  // When the Hessian comes from second-order forward mode.
  H hv[5];
  for (int i = 0; i < 5; ++i) hv[i] = H(at[i], i);
  const H s = f(hv);
  // Then it matches central differences of the exact (Jet) gradient.
  const double step = 1e-6;
  for (int b = 0; b < 5; ++b) {
    J jp[5], jm[5];
    for (int i = 0; i < 5; ++i) {
      jp[i] = J(at[i] + (i == b ? step : 0.0), i);
      jm[i] = J(at[i] - (i == b ? step : 0.0), i);
    }
    const Eigen::Matrix<double, 5, 1> d = (f(jp).v - f(jm).v) / (2 * step);
    for (int a = 0; a < 5; ++a) EXPECT_NEAR(s.h(a, b), d(a), 1e-6 * (1.0 + std::abs(d(a))));
  }
}

// A model nonlinear in every state, input and T, to test the NLP's assembled Hessian.
struct HessianTestModel {
  static constexpr int kNx = 3;
  static constexpr int kNu = 2;
  static constexpr int kNumFinal = 2;
  template <typename T>
  void Dynamics(const T* x, const T* u, T* x_dot) const {
    using std::cos;
    using std::sin;
    x_dot[0] = x[1] * cos(x[2]) + u[0] * u[1];
    x_dot[1] = sin(x[0]) * u[0] - x[1] * x[1] / (1.0 + x[2] * x[2]);
    x_dot[2] = x[0] * x[1] * u[1] + cos(u[0]);
  }
  template <typename T>
  T StageCost(const T* x, const T* u) const {
    using std::sin;
    return x[0] * x[0] * x[1] + sin(x[2]) * u[0] + u[1] * u[1] * u[0];
  }
  template <typename T>
  T TerminalCost(const T* x, const T& horizon) const {
    return x[0] * x[1] * horizon + x[2] * x[2] / horizon;
  }
  template <typename T>
  void FinalConstraint(const T* x, const T& horizon, T* g) const {
    using std::sin;
    g[0] = x[0] * horizon * horizon + sin(x[1]);
    g[1] = x[2] * x[1] * x[0];
  }
};

// eval_h against central differences of the NLP's exact Lagrangian gradient
// obj_factor grad f + jac_g' lambda (from eval_grad_f and eval_jac_g).
void ExpectHessianMatchesDifferencedGradient(bool free_time) {
  using Nlp = internal::CollocationNlp<HessianTestModel>;
  using Index = Ipopt::Index;
  Nlp nlp(HessianTestModel{}, 5, free_time);
  nlp.horizon_s = 1.7;
  Index n = 0, m = 0, nnz_jac = 0, nnz_h = 0;
  Nlp::IndexStyleEnum style;
  ASSERT_TRUE(nlp.get_nlp_info(n, m, nnz_jac, nnz_h, style));
  Eigen::VectorXd x(n), lambda(m);
  for (Index i = 0; i < n; ++i) x(i) = 0.3 + 0.7 * std::sin(1.3 * i + 0.4);
  if (free_time) x(n - 1) = 1.7;
  for (Index r = 0; r < m; ++r) lambda(r) = std::cos(0.9 * r + 0.2);
  const double obj_factor = 0.8;
  std::vector<Index> jr(nnz_jac), jc(nnz_jac), hr(nnz_h), hc(nnz_h);
  ASSERT_TRUE(nlp.eval_jac_g(n, x.data(), true, m, nnz_jac, jr.data(), jc.data(), nullptr));
  ASSERT_TRUE(nlp.eval_h(n, x.data(), true, obj_factor, m, lambda.data(), true, nnz_h, hr.data(),
                         hc.data(), nullptr));
  auto lagrangian_gradient = [&](const Eigen::VectorXd& at) {
    Eigen::VectorXd grad(n);
    std::vector<double> jac(nnz_jac);
    EXPECT_TRUE(nlp.eval_grad_f(n, at.data(), true, grad.data()));
    EXPECT_TRUE(nlp.eval_jac_g(n, at.data(), false, m, nnz_jac, nullptr, nullptr, jac.data()));
    grad *= obj_factor;
    for (Index e = 0; e < nnz_jac; ++e) grad(jc[e]) += jac[e] * lambda(jr[e]);
    return grad;
  };
  // When the Hessian of the Lagrangian is evaluated.
  std::vector<double> h(nnz_h);
  ASSERT_TRUE(nlp.eval_h(n, x.data(), true, obj_factor, m, lambda.data(), true, nnz_h, nullptr,
                         nullptr, h.data()));
  Eigen::MatrixXd hess = Eigen::MatrixXd::Zero(n, n);
  for (Index e = 0; e < nnz_h; ++e) {
    ASSERT_GE(hr[e], hc[e]) << "lower triangle only";
    hess(hr[e], hc[e]) = hess(hc[e], hr[e]) = h[e];
  }
  // Then every entry, in the sparsity pattern or not, matches the differenced gradient.
  const double step = 1e-6;
  double max_entry = 0.0;
  for (Index b = 0; b < n; ++b) {
    Eigen::VectorXd xp = x, xm = x;
    xp(b) += step;
    xm(b) -= step;
    const Eigen::VectorXd d = (lagrangian_gradient(xp) - lagrangian_gradient(xm)) / (2 * step);
    for (Index a = 0; a < n; ++a) {
      EXPECT_NEAR(hess(a, b), d(a), 1e-6 * (1.0 + std::abs(d(a)))) << "entry (" << a << ", " << b << ")";
      max_entry = std::max(max_entry, std::abs(d(a)));
    }
  }
  EXPECT_GT(max_entry, 1.0);  // the test model is not near-linear at this point
}

TEST(CollocationTest, NlpHessianMatchesDifferencedGradientFixedTime) {
  ExpectHessianMatchesDifferencedGradient(false);
}

TEST(CollocationTest, NlpHessianMatchesDifferencedGradientFreeTime) {
  ExpectHessianMatchesDifferencedGradient(true);
}

TEST(CollocationTest, VanDerPolNtgCostWithinOnePercentOfFineCollocation) {
  // Given NTG's van der Pol problem (20 breakpoints, 1 output, order 5, 2 intervals, mult. 3).
  const examples::VanDerPolConfig cfg;
  ntg::NtgSolver ntg(examples::MakeVanDerPolProblem(cfg));
  ASSERT_TRUE(ntg.SetGuess(examples::VanDerPolGuess(cfg)));
  // When NTG solves it and the comparator solves the same problem on 400 nodes.
  const ntg::NtgResult r = ntg.Solve();
  ASSERT_TRUE(r.ok()) << r.message;
  VanDerPolCollocation fine(cfg, 400);
  const CollocationResult ref = fine.Solve();
  ASSERT_TRUE(ref.ok()) << ref.message;
  // Then the costs agree to 1% and the boundary conditions hold to 1e-6.
  const double exact = VanDerPolExactCost(r.trajectory);
  const Eigen::VectorXd z0 = r.trajectory.EvaluateFlat(0.0, {2});
  const Eigen::VectorXd zf = r.trajectory.EvaluateFlat(cfg.horizon_s, {2});
  const double e_x1 = std::abs(z0(0) - cfg.x1_0);
  const double e_x2 = std::abs(z0(1) - cfg.x2_0);
  const double e_f = std::abs(cfg.final_a1 * zf(0) + cfg.final_a2 * zf(1) - cfg.final_b);
  std::printf("van der Pol: NTG cost %.8f (trapezoid, 20 pts), %.8f (Simpson on the spline); "
              "reference (collocation, 400 nodes) %.8f; rel. diff %.3e / %.3e; BC errors "
              "x1(0) %.1e, x2(0) %.1e, final %.1e; NTG %.1f us, IPOPT-400 %d its %.1f ms\n",
              r.cost, exact, ref.cost, r.cost / ref.cost - 1, exact / ref.cost - 1, e_x1, e_x2, e_f,
              1e6 * r.solve_time_s, ref.iterations, 1e3 * ref.solve_time_s);
  RecordProperty("ntg_cost", std::to_string(r.cost));
  RecordProperty("reference_cost", std::to_string(ref.cost));
  EXPECT_NEAR(r.cost, ref.cost, 0.01 * ref.cost);
  EXPECT_NEAR(exact, ref.cost, 0.01 * ref.cost);
  EXPECT_LE(e_x1, 1e-6);
  EXPECT_LE(e_x2, 1e-6);
  EXPECT_LE(e_f, 1e-6);
}

TEST(CollocationTest, VanDerPolComparatorOnTheNtgGridWarmStarts) {
  // Given the comparator on the NTG grid (20 nodes).
  VanDerPolCollocation coarse(examples::VanDerPolConfig{});
  // When solved cold, then warm from its own solution.
  const CollocationResult cold = coarse.Solve();
  const CollocationResult warm = coarse.Solve(true);
  // Then both converge, to the same cost, the warm one in fewer iterations.
  ASSERT_TRUE(cold.ok()) << cold.message;
  ASSERT_TRUE(warm.ok()) << warm.message;
  EXPECT_NEAR(warm.cost, cold.cost, 1e-6);
  EXPECT_LE(cold.max_violation, 1e-6);
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_NEAR(cold.states(0, 0), 1.0, 1e-12);
  std::printf("van der Pol collocation, 20 nodes: cost %.8f, cold %d its %.2f ms, warm %d its %.2f ms\n",
              cold.cost, cold.iterations, 1e3 * cold.solve_time_s, warm.iterations,
              1e3 * warm.solve_time_s);
}

TEST(CollocationTest, HoverMpcCostAgreesWithNtg) {
  // Given the paper's hover MPC (T = 3 s, 11 breakpoints) from hover 6 m off the target.
  planner::HoverMpcConfig cfg;
  model::StateVector x0;
  x0 << -6.0, 0.0, model::kPi / 2, 0.0, 0.0, 0.0;
  const model::InputVector u_hover = model::DuctedFan(cfg.params).HoverInput();
  // When NTG and the comparator (same nodes, q, CLF, bounds and input tie) solve it.
  planner::HoverMpc ntg(cfg);
  const planner::PlannerSolution a = ntg.Solve(0.0, x0, u_hover, {});
  HoverMpcCollocation col(cfg);
  const CollocationResult b = col.Solve(0.0, x0, u_hover, {});
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  // Then the costs agree within 20%, NTG's being the higher: both are the trapezoid over the
  // same 11 points, but NTG has 8 coefficients per output (5 degrees of freedom left after
  // the ties and the 11 residual equalities) while collocation has every node value free
  // (measured: NTG 149.63, collocation 129.95, +15.1%).
  std::printf("hover MPC T=3: NTG cost %.6f (%.2f ms), collocation %.6f (%d its, %.2f ms), "
              "rel. diff %.3e\n",
              a.cost, 1e3 * a.solve_time_s, b.cost, b.iterations, 1e3 * b.solve_time_s,
              a.cost / b.cost - 1);
  EXPECT_NEAR(a.cost, b.cost, 0.20 * b.cost);
  EXPECT_GE(a.cost, 0.99 * b.cost);
  EXPECT_LE(b.max_violation, 1e-6);
  for (int i = 0; i < b.inputs.rows(); ++i) {
    EXPECT_LE(b.inputs(i, 0), cfg.fxb_max_n + 1e-6);
    EXPECT_GE(b.inputs(i, 0), cfg.fxb_min_n - 1e-6);
  }
  // And a warm re-solve 50 ms later converges.
  const CollocationResult c = col.Solve(0.05, x0, u_hover, {});
  EXPECT_TRUE(c.ok()) << c.message;
}

TEST(CollocationTest, MinTimeConvergesColdAndWarm) {
  // Given the paper's minimum-time problem (21 nodes, free T).
  const examples::MinTimeConfig cfg;
  MinTimeCollocation col(cfg);
  // When solved cold, then warm for a goal 10 cm further.
  const CollocationResult cold = col.Solve();
  col.SetFinalPosition(cfg.xf_m + 0.1, cfg.zf_m);
  const CollocationResult warm = col.Solve(true);
  // Then both converge, the farther goal taking longer.
  ASSERT_TRUE(cold.ok()) << cold.message;
  ASSERT_TRUE(warm.ok()) << warm.message;
  EXPECT_GT(warm.horizon_s, cold.horizon_s);
  std::printf("min time collocation: T %.6f s cold (%d its, %.2f ms), T %.6f s warm (%d its, %.2f ms)\n",
              cold.horizon_s, cold.iterations, 1e3 * cold.solve_time_s, warm.horizon_s,
              warm.iterations, 1e3 * warm.solve_time_s);
}

}  // namespace
}  // namespace harrier::collocation
