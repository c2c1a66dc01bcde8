#include "harrier/tracker/controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <cstdio>

#include "harrier/model/angle.hpp"
#include "harrier/model/lqr.hpp"
#include "harrier/model/steady_flight.hpp"

namespace harrier::tracker {
namespace {

using model::InputVector;
using model::StateVector;

using model::kPi;

TEST(TwoDofControllerTest, GainEqualsRInverseBTransposeP) {
  // Given the default fan and the paper's weights
  const model::DuctedFan fan;
  const TrackerConfig config;
  const TwoDofController ctrl(fan, config);
  // Then K = R^-1 B' P with P solving the hover CARE
  const model::Linearization lin =
      fan.Linearize(model::DuctedFan::HoverState(0, 0), fan.HoverInput());
  const Eigen::Matrix2d R = config.r_diag.asDiagonal();
  const GainMatrix expected = R.inverse() * lin.B.transpose() * ctrl.hover_riccati();
  EXPECT_LT((ctrl.hover_gain() - expected).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd Q = config.q_diag.asDiagonal();
  EXPECT_LT(model::CareResidual(lin.A, lin.B, Q, R, ctrl.hover_riccati()), 1e-9);
}

TEST(TwoDofControllerTest, ZeroErrorGivesFeedforward) {
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, TrackerConfig{});
  Reference ref = ctrl.HoverReference(0.5, -0.2);
  ref.u_d = InputVector(5.0, 0.3);
  EXPECT_LT((ctrl.Compute(ref.x_d, ref) - ref.u_d).norm(), 1e-12);
}

TEST(TwoDofControllerTest, FeedbackSignStabilises) {
  // Given the vehicle 0.1 m to the right of the reference (x positive)
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, TrackerConfig{});
  const Reference ref = ctrl.HoverReference(0.0, 0.0);
  StateVector x_hat = ref.x_d;
  x_hat(model::kX) = 0.1;
  const InputVector u = ctrl.Compute(x_hat, ref);
  // Then u = u_d + K (x_d - x_hat) exactly (no saturation at this size)
  EXPECT_LT((u - (ref.u_d - ctrl.hover_gain().col(model::kX) * 0.1)).norm(), 1e-12);
  // And z below the reference (z down, positive) asks for more thrust
  x_hat = ref.x_d;
  x_hat(model::kZ) = 0.1;
  EXPECT_GT(ctrl.Compute(x_hat, ref)(0), ref.u_d(0));
}

TEST(TwoDofControllerTest, SaturatesToLimits) {
  const model::DuctedFan fan;
  const TrackerConfig config;
  const TwoDofController ctrl(fan, config);
  const Reference ref = ctrl.HoverReference(0.0, 0.0);
  StateVector x_hat = ref.x_d;
  x_hat(model::kX) = 100.0;
  x_hat(model::kZ) = 100.0;
  const InputVector u = ctrl.Compute(x_hat, ref);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GE(u(i), config.u_min(i));
    EXPECT_LE(u(i), config.u_max(i));
  }
  EXPECT_TRUE(u(0) == config.u_max(0) || u(1) == config.u_min(1) || u(1) == config.u_max(1));
}

TEST(TwoDofControllerTest, ThetaErrorIsWrapped) {
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, TrackerConfig{});
  const Reference ref = ctrl.HoverReference(0.0, 0.0);
  StateVector x_a = ref.x_d;
  x_a(model::kTheta) += 0.01;
  StateVector x_b = x_a;
  x_b(model::kTheta) -= 2.0 * kPi;
  EXPECT_LT((ctrl.Compute(x_a, ref) - ctrl.Compute(x_b, ref)).norm(), 1e-9);
}

TEST(TwoDofControllerTest, NonFiniteInputFallsBackToFeedforward) {
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, TrackerConfig{});
  Reference ref = ctrl.HoverReference(0.0, 0.0);
  ref.u_d = InputVector(20.0, 0.5);  // beyond u_max(0): clamped
  StateVector x_hat = ref.x_d;
  x_hat(model::kXDot) = std::nan("");
  EXPECT_EQ(ctrl.Compute(x_hat, ref), InputVector(12.0, 0.5));
  ref.u_d(1) = std::nan("");
  EXPECT_EQ(ctrl.Compute(ref.x_d, ref), fan.HoverInput());
}

TEST(TwoDofControllerTest, BadConfigThrowsWithFieldName) {
  const model::DuctedFan fan;
  TrackerConfig config;
  config.r_diag(1) = 0.0;
  try {
    TwoDofController ctrl(fan, config);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("TwoDofController(): r_diag[1] = 0"), std::string::npos)
        << e.what();
  }
  config = TrackerConfig{};
  config.u_max(0) = 3.0;  // below the 4 N hover thrust
  EXPECT_THROW(TwoDofController(fan, config), std::invalid_argument);
}

TEST(TwoDofControllerTest, UndetectableWeightsThrowRuntimeError) {
  // Given Q = 0 on every position: the open-loop integrators are undetectable, so the
  // "stabilising" solution does not exist (P -> 0 leaves marginal modes)
  const model::DuctedFan fan;
  TrackerConfig config;
  config.q_diag.setZero();
  EXPECT_THROW(TwoDofController(fan, config), std::runtime_error);
}

TEST(TwoDofControllerTest, GainScheduleMatchesLqrAtGridPointsAndHoldsBeyondSpan) {
  // Given the default 17-point schedule over +-0.8 rad
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, TrackerConfig{});
  Reference ref = ctrl.HoverReference(0.0, 0.0);
  // When theta_d is hover, Then the hover gain
  EXPECT_LT((ctrl.Gain(ref) - ctrl.hover_gain()).norm(), 1e-12);
  // When theta_d is a grid point (pi/2 + 0.4), Then the LQR gain of that linearisation
  ref.x_d(model::kTheta) = kPi / 2 + 0.4;
  model::StateVector q = ref.x_d;
  const model::Linearization lin = fan.Linearize(q, fan.HoverInput());
  const TrackerConfig config;
  const model::CareResult care = model::SolveCare(lin.A, lin.B, Eigen::MatrixXd(config.q_diag.asDiagonal()),
                                                  Eigen::MatrixXd(config.r_diag.asDiagonal()));
  ASSERT_TRUE(care.ok);
  EXPECT_LT((ctrl.Gain(ref) - care.K).norm(), 1e-9);
  EXPECT_GT((care.K - ctrl.hover_gain()).norm(), 1e-3);  // the schedule does change K
  // When between grid points, Then between their gains
  ref.x_d(model::kTheta) = kPi / 2 + 0.425;
  const GainMatrix mid = ctrl.Gain(ref);
  ref.x_d(model::kTheta) = kPi / 2 + 0.45;
  const GainMatrix next = ctrl.Gain(ref);
  EXPECT_LT((mid - 0.5 * (care.K + next)).norm(), 1e-9);
  // When beyond the span, Then the edge gain is held
  ref.x_d(model::kTheta) = kPi / 2 + 0.8;
  const GainMatrix edge = ctrl.Gain(ref);
  ref.x_d(model::kTheta) = kPi / 2 + 1.2;
  EXPECT_LT((ctrl.Gain(ref) - edge).norm(), 1e-12);
}

TEST(TwoDofControllerTest, InnerThetaLoopAddsPdOnVectoringForTrajectoryReferencesOnly) {
  const model::DuctedFan fan;
  TrackerConfig config;
  config.theta_kp_n_per_rad = 2.0;
  config.theta_kd_n_s_per_rad = 0.5;
  const TwoDofController ctrl(fan, config);
  Reference ref = ctrl.HoverReference(0.0, 0.0);
  model::StateVector x_hat = ref.x_d;
  x_hat(model::kTheta) += 0.01;     // pitched 0.01 rad past the reference
  x_hat(model::kThetaDot) = -0.02;  // rotating back
  const model::InputVector u_plain = ctrl.Compute(x_hat, ref);
  ref.inner_loop = true;
  const model::InputVector u_inner = ctrl.Compute(x_hat, ref);
  EXPECT_NEAR(u_inner(0), u_plain(0), 1e-12);
  EXPECT_NEAR(u_inner(1) - u_plain(1), 2.0 * (-0.01) + 0.5 * 0.02, 1e-12);
}

TEST(TwoDofControllerTest, ScheduleSettingsAreValidated) {
  const model::DuctedFan fan;
  TrackerConfig config;
  config.gain_schedule_points = 0;
  EXPECT_THROW(TwoDofController(fan, config), std::invalid_argument);
  config = TrackerConfig{};
  config.theta_kp_n_per_rad = -1.0;
  EXPECT_THROW(TwoDofController(fan, config), std::invalid_argument);
}

}  // namespace
}  // namespace harrier::tracker

namespace harrier::tracker {
namespace {

TrackerConfig ForwardFlightConfig() {
  TrackerConfig c;
  c.forward_flight.enabled = true;
  return c;
}

TEST(ForwardFlightGainsTest, EveryGridPointClosesAStableLoop) {
  // Given the forward flight schedule over theta in [0.3, pi - 0.3] and x' in [-6, 6] m/s
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, ForwardFlightConfig());
  const GainGrid& grid = ctrl.forward_flight_gains();
  ASSERT_EQ(grid.gains.size(), 13u * 13u);
  // Then A - B K is stable at every point, checked independently of the constructor's check
  double worst = -1e9;
  for (int i = 0; i < grid.theta_points; ++i) {
    for (int j = 0; j < grid.velocity_points; ++j) {
      StateVector q = StateVector::Zero();
      q(model::kTheta) = grid.theta_min + (grid.theta_max - grid.theta_min) * i / (grid.theta_points - 1);
      q(model::kXDot) = grid.velocity_min + (grid.velocity_max - grid.velocity_min) * j / (grid.velocity_points - 1);
      const model::Linearization lin =
          fan.Linearize(q, model::TranslationalBalanceInput(fan.params(), q));
      const GainMatrix K = grid.At(q(model::kTheta), q(model::kXDot));
      const model::StateMatrix closed = lin.A - lin.B * K;
      const double real = Eigen::EigenSolver<model::StateMatrix>(closed, false).eigenvalues().real().maxCoeff();
      EXPECT_LT(real, 0.0) << "theta " << q(model::kTheta) << " v " << q(model::kXDot);
      worst = std::max(worst, real);
    }
  }
  EXPECT_NEAR(worst, grid.worst_closed_loop_real, 1e-9);
  std::printf("worst closed-loop real part over the grid: %.4f 1/s\n", worst);
}

TEST(ForwardFlightGainsTest, ForwardFlightReferencesUseTheGridAndHoverOnesTheHoverSchedule) {
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, ForwardFlightConfig());
  Reference ref = ctrl.HoverReference(0.0, 0.0);
  ref.x_d(model::kXDot) = 4.0;
  ref.x_d(model::kTheta) = 1.3;
  const GainMatrix hover_schedule = ctrl.Gain(ref);
  ref.forward_flight = true;
  const GainMatrix forward = ctrl.Gain(ref);
  EXPECT_GT((forward - hover_schedule).norm(), 1e-2);
  EXPECT_LT((forward - ctrl.forward_flight_gains().At(1.3, 4.0)).norm(), 1e-12);
  // Less weight on x: a smaller x gain than hover's
  EXPECT_LT(std::abs(forward(model::kU0, model::kX)) + std::abs(forward(model::kU1, model::kX)),
            std::abs(ctrl.hover_gain()(model::kU0, model::kX)) + std::abs(ctrl.hover_gain()(model::kU1, model::kX)));
}

TEST(ForwardFlightGainsTest, ScheduledLawHoldsSteadyForwardFlightAfterAnOffset) {
  // Given steady flight at 4 m/s as the reference, and the fan 20 cm low and pitched 0.1 rad
  const model::DuctedFan fan;
  const TwoDofController ctrl(fan, ForwardFlightConfig());
  const model::SteadyFlight trim = model::SolveSteadyFlight(fan.params(), 4.0);
  ASSERT_TRUE(trim.ok);
  StateVector x = trim.State(0.0, 0.2, 4.0);
  x(model::kTheta) += 0.1;
  // When the scheduled law flies it for 10 s on the nonlinear model (RK4 at 5 ms)
  const double dt = 0.005;
  double t = 0.0;
  for (int k = 0; k < 2000; ++k, t += dt) {
    auto f = [&](const StateVector& s) {
      Reference ref{trim.State(4.0 * t, 0.0, 4.0), trim.input, true, true};
      return fan.Derivative(s, ctrl.Compute(s, ref));
    };
    const StateVector k1 = f(x), k2 = f(x + 0.5 * dt * k1), k3 = f(x + 0.5 * dt * k2), k4 = f(x + dt * k3);
    x += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  // Then it flies level at the reference's altitude, pitch and speed
  EXPECT_NEAR(x(model::kZ), 0.0, 0.01);
  EXPECT_NEAR(x(model::kTheta), trim.theta_rad, 0.01);
  EXPECT_NEAR(x(model::kXDot), 4.0, 0.01);
}

TEST(ForwardFlightGainsTest, BadScheduleSettingsAreRefusedWithTheirField) {
  const model::DuctedFan fan;
  TrackerConfig c = ForwardFlightConfig();
  c.forward_flight.theta_points = 0;
  EXPECT_NE(c.Validate().find("forward_flight.theta_points"), std::string::npos);
  c = ForwardFlightConfig();
  c.forward_flight.velocity_max_mps = -7.0;
  EXPECT_NE(c.Validate().find("forward_flight.velocity_max_mps"), std::string::npos);
  c = ForwardFlightConfig();
  c.forward_flight.q_diag.setZero();  // nothing to stabilise: the open loop is not stable
  EXPECT_THROW(TwoDofController(fan, c), std::runtime_error);
}

}  // namespace
}  // namespace harrier::tracker
