#include <gtest/gtest.h>

#include <limits>

#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/model/pvtol.hpp"
#include "harrier/ntg/solver.hpp"

namespace harrier::examples {
namespace {

model::StateVector StateAt(const model::PvtolParams& p, const model::SplineTrajectory& traj, double t,
                           model::InputVector* u) {
  const Eigen::VectorXd z = traj.EvaluateFlat(t, {4, 4});
  model::StateVector x;
  PvtolFromFlat(p, z.data(), x.data(), u->data());
  return x;
}

TEST(PvtolNtgTest, PointToPointEndsWithinOneCentimetreAfterRk4) {
  // Given a hover-to-hover move of (2, 1) m in 4 s with input bounds.
  PvtolPointToPointConfig cfg;
  ntg::NtgSolver solver(MakePvtolPointToPoint(cfg));
  ASSERT_TRUE(solver.SetGuess(PvtolLinearGuess(cfg)));
  // When solved from a cold start.
  const ntg::NtgResult result = solver.Solve();
  // Then it converges with the input bounds met at every breakpoint.
  ASSERT_EQ(result.status, ntg::NtgStatus::kConverged) << result.message;
  EXPECT_LE(result.max_violation, 1e-6);
  for (int i = 0; i < cfg.num_breakpoints; ++i) {
    model::InputVector u;
    StateAt(cfg.params, result.trajectory, cfg.horizon_s * i / (cfg.num_breakpoints - 1), &u);
    EXPECT_GE(u(0), cfg.u_lower(0) - 1e-6);
    EXPECT_LE(u(0), cfg.u_upper(0) + 1e-6);
    EXPECT_GE(u(1), cfg.u_lower(1) - 1e-6);
    EXPECT_LE(u(1), cfg.u_upper(1) + 1e-6);
  }
  // And integrating the model (RK4, 1 ms, u(t) evaluated at the stage times) with the
  // computed inputs from the initial state ends within 1 cm of the target.
  const model::Pvtol plant(cfg.params);
  model::StateVector x = model::Pvtol::HoverState(cfg.x0_m, cfg.y0_m);
  const double dt = 1e-3;
  const int steps = static_cast<int>(std::round(cfg.horizon_s / dt));
  auto input = [&](double t) {
    model::InputVector u;
    StateAt(cfg.params, result.trajectory, t, &u);
    return u;
  };
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const model::StateVector k1 = plant.Derivative(x, input(t));
    const model::StateVector k2 = plant.Derivative(x + 0.5 * dt * k1, input(t + 0.5 * dt));
    const model::StateVector k3 = plant.Derivative(x + 0.5 * dt * k2, input(t + 0.5 * dt));
    const model::StateVector k4 = plant.Derivative(x + dt * k3, input(t + dt));
    x += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  const double miss = std::hypot(x(0) - cfg.xf_m, x(1) - cfg.yf_m);
  RecordProperty("final_position_error_m", std::to_string(miss));
  std::printf("PVTOL p2p: cost %.6f, %d outer / %d inner its, %.1f us, miss %.2e m\n", result.cost,
              result.outer_iterations, result.inner_iterations, 1e6 * result.solve_time_s, miss);
  EXPECT_LT(miss, 0.01);
  // The flat map's end state is the target hover exactly.
  model::InputVector u_end;
  const model::StateVector x_end = StateAt(cfg.params, result.trajectory, cfg.horizon_s, &u_end);
  EXPECT_NEAR(x_end(0), cfg.xf_m, 1e-9);
  EXPECT_NEAR(x_end(1), cfg.yf_m, 1e-9);
  EXPECT_NEAR(x_end(2), 0.0, 1e-9);
}

TEST(PvtolNtgTest, CeresProblemBackendReachesTheSameOptimum) {
  PvtolPointToPointConfig cfg;
  ntg::NtgOptions tiny_opts;
  ntg::NtgOptions ceres_opts;
  ceres_opts.backend = ntg::NtgBackend::kCeresProblem;
  ntg::NtgSolver a(MakePvtolPointToPoint(cfg), tiny_opts);
  ntg::NtgSolver b(MakePvtolPointToPoint(cfg), ceres_opts);
  ASSERT_TRUE(a.SetGuess(PvtolLinearGuess(cfg)));
  ASSERT_TRUE(b.SetGuess(PvtolLinearGuess(cfg)));
  const ntg::NtgResult ra = a.Solve();
  const ntg::NtgResult rb = b.Solve();
  ASSERT_TRUE(ra.ok()) << ra.message;
  ASSERT_TRUE(rb.ok()) << rb.message;
  EXPECT_NEAR(ra.cost, rb.cost, 1e-5 * ra.cost);
}

TEST(PvtolNtgTest, AnEqualityRowAtInfinityIsRefused) {
  // Given the PVTOL problem with one input-bound row made an "equality" at +inf.
  ntg::OcpProblem p = MakePvtolPointToPoint(PvtolPointToPointConfig{});
  ASSERT_EQ(p.Validate(), "");
  ASSERT_FALSE(p.trajectory_constraints.empty());
  p.trajectory_constraints[0].lower(0) = std::numeric_limits<double>::infinity();
  p.trajectory_constraints[0].upper(0) = std::numeric_limits<double>::infinity();
  // Then Validate() names the row (the merit functions would be infinite on it).
  EXPECT_NE(p.Validate().find("an equality needs a finite value"), std::string::npos) << p.Validate();
}

}  // namespace
}  // namespace harrier::examples
