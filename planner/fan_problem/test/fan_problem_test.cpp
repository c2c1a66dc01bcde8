#include "harrier/fan_problem/fan_problem.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "harrier/model/angle.hpp"

namespace harrier::fan_problem {
namespace {

namespace flat = model::flat;
constexpr int kFlat = model::kDuctedFanFlatDim;

// Z of a hover at the origin with the given extra entries.
std::array<double, kFlat> Hover() {
  std::array<double, kFlat> z{};
  z[flat::kTheta] = model::kPi / 2;
  return z;
}

TEST(FanProblem, RowsAtHoverAreTheTrimsAndZero) {
  const model::DuctedFanParams params;
  const auto memo = std::make_shared<FlatMapMemo>(params);
  const ntg::PointConstraint dynamics = DynamicsConstraint(memo);
  const InputBox box{0.0, 9.0, -3.0, 3.0};
  const ntg::PointConstraint inputs = InputConstraint(memo, box, true);
  const std::array<double, kFlat> z = Hover();
  double phi = 1.0;
  ASSERT_TRUE(dynamics.function->Evaluate(z.data(), 2.0, &phi, nullptr));
  EXPECT_NEAR(phi, 0.0, 1e-12);
  double u[2] = {0.0, 1.0};
  ASSERT_TRUE(inputs.function->Evaluate(z.data(), 2.0, u, nullptr));
  EXPECT_NEAR(u[0], params.mg_eff_n, 1e-12);  // F_Xb holds the weight at theta = pi/2
  EXPECT_NEAR(u[1], 0.0, 1e-12);
  EXPECT_TRUE(inputs.also_between);
  EXPECT_FALSE(dynamics.also_between);  // an equality between breakpoints over-constrains
  EXPECT_EQ(inputs.lower(0), box.fxb_min_n);
  EXPECT_EQ(inputs.upper(0), box.fxb_max_n);
  EXPECT_EQ(inputs.lower(1), box.fzb_min_n);
  EXPECT_EQ(inputs.upper(1), box.fzb_max_n);
  EXPECT_EQ(dynamics.lower(0), 0.0);
  EXPECT_EQ(dynamics.upper(0), 0.0);
}

TEST(FanProblem, DynamicsRowIsTheResidualOverRf) {
  const model::DuctedFanParams params;
  const auto memo = std::make_shared<FlatMapMemo>(params);
  const ntg::PointConstraint dynamics = DynamicsConstraint(memo);
  std::array<double, kFlat> z = Hover();
  z[flat::kXDot] = 1.5;
  z[flat::kThetaDdot] = 0.7;
  z[flat::kZDdot] = -0.4;
  double residual = 0.0;
  model::DuctedFanFromFlat(params, z.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr),
                           &residual);
  double g = 0.0;
  ASSERT_TRUE(dynamics.function->Evaluate(z.data(), 1.0, &g, nullptr));
  EXPECT_DOUBLE_EQ(g, residual / params.r_f_m);
  EXPECT_GT(std::abs(g), 1e-3);
}

// The memo is keyed on the whole Z: alternating points never returns a stale entry.
TEST(FanProblem, MemoReturnsBitwiseWhatTheMapDoes) {
  const model::DuctedFanParams params;
  FlatMapMemo memo(params);
  std::array<double, kFlat> a = Hover();
  std::array<double, kFlat> b = Hover();
  a[flat::kXDot] = 0.8;
  b[flat::kXDot] = 0.8;
  b[flat::kTheta] += 1e-12;  // one ulp-scale change must miss
  for (const auto* z : {&a, &b, &a, &a, &b}) {
    double u[2], phi, u_ref[2], phi_ref;
    memo.InputsAndResidual(z->data(), u, &phi);
    model::DuctedFanFromFlat(params, z->data(), static_cast<double*>(nullptr), u_ref, &phi_ref);
    EXPECT_EQ(u[0], u_ref[0]);
    EXPECT_EQ(u[1], u_ref[1]);
    EXPECT_EQ(phi, phi_ref);
  }
}

TEST(FanProblem, AltitudeRowIsLinearInZ) {
  const ntg::PointConstraint c = AltitudeExcursionConstraint(0.5);
  std::array<double, kFlat> z = Hover();
  z[flat::kZ] = -0.3;
  double g = 0.0;
  std::array<double, kFlat + 1> jac{};
  ASSERT_TRUE(c.function->Evaluate(z.data(), 1.0, &g, jac.data()));
  EXPECT_DOUBLE_EQ(g, -0.3);
  for (int i = 0; i <= kFlat; ++i) EXPECT_EQ(jac[i], i == flat::kZ ? 1.0 : 0.0) << i;
  EXPECT_EQ(c.lower(0), -0.5);
  EXPECT_EQ(c.upper(0), 0.5);
  EXPECT_TRUE(c.also_between);
  EXPECT_EQ(c.function->NonlinearFlatMask(), 0u);
}

TEST(FanProblem, TimeCostHalfSquareIsT) {
  const auto cost = TimeCost();
  const std::array<double, kFlat> z = Hover();
  double r = 0.0;
  std::array<double, kFlat + 1> jac{};
  ASSERT_TRUE(cost->Evaluate(z.data(), 2.5, &r, jac.data()));
  EXPECT_DOUBLE_EQ(0.5 * r * r, 2.5);
  EXPECT_NEAR(jac[kFlat], 1.0 / std::sqrt(5.0), 1e-12);  // d sqrt(2T)/dT
  for (int i = 0; i < kFlat; ++i) EXPECT_EQ(jac[i], 0.0);
}

TEST(FanProblem, InitialValuesTieTheClampedInput) {
  const model::DuctedFanParams params;
  model::StateVector x0;
  x0 << 0.3, -0.2, model::kPi / 2 + 0.1, 0.5, -0.1, 0.2;
  const model::InputVector u_prev(20.0, -5.0);  // outside the box on both axes
  const InputBox box{0.0, 9.0, -3.0, 3.0};
  const auto untied = InitialValues(params, x0, u_prev, nullptr);
  ASSERT_EQ(untied.size(), 3u);
  EXPECT_EQ(untied[flat::kOutputX], (std::vector<double>{0.3, 0.5}));
  EXPECT_EQ(untied[flat::kOutputZ], (std::vector<double>{-0.2, -0.1}));
  EXPECT_EQ(untied[flat::kOutputTheta], (std::vector<double>{x0(model::kTheta), 0.2}));
  const auto tied = InitialValues(params, x0, u_prev, &box);
  const Eigen::Vector3d acc =
      model::DuctedFanAccelerations<double>(params, x0, model::InputVector(9.0, -3.0));
  ASSERT_EQ(tied[flat::kOutputX].size(), 3u);
  EXPECT_DOUBLE_EQ(tied[flat::kOutputX][2], acc(0));
  EXPECT_DOUBLE_EQ(tied[flat::kOutputZ][2], acc(1));
  EXPECT_EQ(tied[flat::kOutputTheta].size(), 2u);  // theta'' is the dynamics row's
  EXPECT_EQ(TiedAccelerations(params, x0, u_prev, box), acc);
}

// The family's minimum-time problem (the paper's sec. 5.2): a point-to-point flight.
ntg::OcpProblem MinTime(const model::DuctedFanParams& params, double xf_m) {
  ntg::OcpProblem p;
  p.outputs = Outputs(model::BSplineSpec{5, 4, 3});
  p.num_breakpoints = 11;
  p.horizon_s = 3.0;
  p.free_final_time = true;
  p.initial_values = {{0, 0, 0}, {0, 0, 0}, {model::kPi / 2, 0}};
  p.final_values = {{xf_m, 0, 0}, {0, 0, 0}, {model::kPi / 2, 0}};
  p.final_cost = TimeCost();
  const auto memo = std::make_shared<FlatMapMemo>(params);
  p.trajectory_constraints.push_back(DynamicsConstraint(memo));
  p.trajectory_constraints.push_back(InputConstraint(memo, InputBox{0.0, 9.0, -3.0, 3.0}, false));
  return p;
}

std::vector<Eigen::VectorXd> Ramp(int n, double xf_m) {
  return {Eigen::VectorXd::LinSpaced(n, 0.0, xf_m), Eigen::VectorXd::Zero(n),
          Eigen::VectorXd::Constant(n, model::kPi / 2)};
}

class WarmSolve : public ::testing::Test {
 protected:
  WarmSolve() : solver_(MinTime(params_, 2.0)) {
    n_ = model::BSplineSpec{5, 4, 3}.NumCoefficients();
  }
  std::function<void()> Cold() {
    return [this] {
      ++cold_guesses_;
      solver_.ResetMultipliers();
      solver_.SetHorizon(3.0);
      solver_.SetGuess(Ramp(n_, 2.0));
    };
  }
  model::DuctedFanParams params_;
  ntg::NtgSolver solver_;
  int n_ = 0;
  int cold_guesses_ = 0;
};

TEST_F(WarmSolve, ColdStartGuessesOnceAndConverges) {
  WarmSolveReport report;
  const ntg::NtgResult r = WarmStartedSolve(&solver_, false, Cold(), 0.0, ntg::kInf, &report);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(cold_guesses_, 1);
  EXPECT_FALSE(report.warm_started);
  EXPECT_FALSE(report.cold_checked);
  EXPECT_GT(r.horizon_s, 0.5);
  EXPECT_LT(r.horizon_s, 3.0);
}

TEST_F(WarmSolve, WarmStartKeepsTheGuess) {
  WarmSolveReport report;
  ASSERT_TRUE(WarmStartedSolve(&solver_, false, Cold(), 0.0, ntg::kInf, &report).ok());
  const ntg::NtgResult warm = WarmStartedSolve(&solver_, true, Cold(), 0.0, ntg::kInf, &report);
  ASSERT_TRUE(warm.ok());
  EXPECT_EQ(cold_guesses_, 1);
  EXPECT_TRUE(report.warm_started);
  EXPECT_FALSE(report.cold_checked);
}

// A converged warm plan above the threshold is checked against a cold solve; the cold one
// is no cheaper here (both reach the same minimum), so the warm plan and its solver state stay.
TEST_F(WarmSolve, CheckAboveThresholdKeepsTheCheaperPlan) {
  WarmSolveReport report;
  const ntg::NtgResult first = WarmStartedSolve(&solver_, false, Cold(), 0.0, ntg::kInf, &report);
  ASSERT_TRUE(first.ok());
  const ntg::NtgSolver::Snapshot before = solver_.Save();
  const ntg::NtgResult checked = WarmStartedSolve(&solver_, true, Cold(), 0.0, 0.0, &report);
  ASSERT_TRUE(checked.ok());
  EXPECT_TRUE(report.cold_checked);
  EXPECT_EQ(cold_guesses_, 2);
  if (report.cold_kept) {
    EXPECT_FALSE(report.warm_started);
  } else {
    EXPECT_TRUE(report.warm_started);
    // Restored: the variables are the warm solve's, not the cold one's.
    EXPECT_LT((solver_.variables() - before.v).lpNorm<Eigen::Infinity>(), 1e-6);
  }
  // Iterations of both solves are counted.
  EXPECT_GE(checked.outer_iterations, 1);
}

// A warm solve that fails (here: no iterations to converge in) is retried once from cold,
// and the report says the plan is not a warm one.
TEST_F(WarmSolve, FailedWarmSolveRetriesColdOnce) {
  ntg::NtgOptions few;
  few.sqp_max_iterations = 1;
  few.sqp_fallback = false;
  few.sqp_cold_start_al_tolerance = 0.0;
  ntg::NtgSolver solver(MinTime(params_, 2.0), few);
  int colds = 0;
  const auto cold = [&] {
    ++colds;
    solver.ResetMultipliers();
    solver.SetGuess(Ramp(n_, 2.0));
  };
  solver.SetGuess(Ramp(n_, -3.0));  // a warm guess far from the flight asked for
  WarmSolveReport report;
  const ntg::NtgResult r = WarmStartedSolve(&solver, true, cold, 0.0, ntg::kInf, &report);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(colds, 1);
  EXPECT_FALSE(report.warm_started);
  EXPECT_GE(r.outer_iterations, 2);  // the warm attempt's and the retry's
}

// Out of time, a warm failure is not retried (the budget is spent).
TEST_F(WarmSolve, TimeLimitIsNotRetried) {
  ntg::NtgOptions tight;
  tight.max_solve_time_s = 1e-9;
  ntg::NtgSolver solver(MinTime(params_, 2.0), tight);
  int colds = 0;
  solver.SetGuess(Ramp(n_, -3.0));
  WarmSolveReport report;
  const ntg::NtgResult r =
      WarmStartedSolve(&solver, true, [&] { ++colds; }, tight.max_solve_time_s, ntg::kInf, &report);
  EXPECT_EQ(r.status, ntg::NtgStatus::kTimeLimit);
  EXPECT_EQ(colds, 0);
  EXPECT_TRUE(report.warm_started);
}

}  // namespace
}  // namespace harrier::fan_problem
