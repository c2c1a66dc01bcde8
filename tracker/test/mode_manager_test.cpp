#include "harrier/tracker/mode_manager.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "harrier/model/angle.hpp"
#include "harrier/model/bspline.hpp"

namespace harrier::tracker {
namespace {

using model::kPi;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // a system-clock time [ns]

// A hover-at-(x, z) trajectory of horizon T: every output constant.
model::SplineTrajectory HoverSpline(double x_m, double z_m, double horizon_s) {
  const model::BSplineSpec spec{5, 4, 4};
  std::vector<double> knots = model::MakeClampedKnots(spec);
  for (double& k : knots) k *= horizon_s;
  model::SplineTrajectory t;
  t.horizon_s = horizon_s;
  for (double value : {x_m, z_m, kPi / 2}) {
    t.outputs.push_back({spec.order, knots, Eigen::VectorXd::Constant(spec.NumCoefficients(), value)});
  }
  return t;
}

TrajectorySample Sample(const std::string& source, int64_t t_start_ns, int64_t received_ns,
                        double x_m = 1.0, double horizon_s = 2.0) {
  TrajectorySample s;
  s.spline = HoverSpline(x_m, 0.0, horizon_s);
  s.t_start_ns = t_start_ns;
  s.received_ns = received_ns;
  s.source = source;
  s.seq = 7;
  return s;
}

class ModeManagerTest : public ::testing::Test {
 protected:
  model::DuctedFan fan_;
  TwoDofController controller_{fan_, TrackerConfig{}};
  ModeManagerConfig config_;  // trajectory 0.25 s, state 0.05 s
  ModeManager modes_{fan_.params(), config_};
};

TEST(ModeManagerHoverTest, AFarTargetIsApproachedWithinTheHoverErrorBound) {
  // Given a hover fallback bounded to 0.5 m and a target 6 m away in x, 0.2 m in z
  const model::DuctedFan fan;
  const TwoDofController controller(fan, TrackerConfig{});
  ModeManagerConfig config;
  config.hover_max_position_error_m = 0.5;
  ModeManager modes(fan.params(), config);
  modes.SetHoverTarget(0.0, 0.2);
  const model::StateVector x_hat = model::DuctedFan::HoverState(-6.0, 0.0);
  // Then the reference is 0.5 m toward it in x and at it in z
  const ReferenceChoice c = modes.OnState(kT0, kT0, controller, &x_hat);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kX), -5.5);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kZ), 0.2);
  // and the command asks what a 0.5 m step asks, not a 6 m one
  const model::InputVector u = controller.Compute(x_hat, c.reference);
  const model::InputVector u_far = controller.Compute(x_hat, controller.HoverReference(0.0, 0.2));
  EXPECT_LT(std::abs(u(1)), std::abs(u_far(1)));
}

TEST(ModeManagerHoverTest, BeforeAnyTargetTheVehicleHoldsWhereItIs) {
  const model::DuctedFan fan;
  const TwoDofController controller(fan, TrackerConfig{});
  ModeManager modes(fan.params(), ModeManagerConfig{});
  EXPECT_FALSE(modes.has_target());
  const model::StateVector x_hat = model::DuctedFan::HoverState(-6.0, 0.3);
  const ReferenceChoice c = modes.OnState(kT0, kT0, controller, &x_hat);
  EXPECT_TRUE(modes.has_target());
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kX), -6.0);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kZ), 0.3);
  // and it stays there while the vehicle moves, until a mission says otherwise
  const model::StateVector moved = model::DuctedFan::HoverState(-5.9, 0.3);
  EXPECT_DOUBLE_EQ(modes.OnState(kT0, kT0, controller, &moved).reference.x_d(model::kX), -6.0);
}

TEST_F(ModeManagerTest, HoversAtTheTargetBeforeAnyTrajectory) {
  // Given a mission target and no trajectory
  modes_.SetHoverTarget(0.5, -0.2);
  // When an estimate arrives
  const ReferenceChoice c = modes_.OnState(kT0, kT0, controller_);
  // Then the reference is the hover LQR's at the target, and the first mode is announced
  EXPECT_FALSE(c.from_trajectory);
  EXPECT_EQ(modes_.mode(), Mode::kHover);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kX), 0.5);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kZ), -0.2);
  ASSERT_TRUE(c.change.has_value());
  EXPECT_STREQ(c.change->why, "no trajectory");
  // and a second estimate changes nothing
  EXPECT_FALSE(modes_.OnState(kT0 + 5 * kMs, kT0 + 5 * kMs, controller_).change.has_value());
}

TEST_F(ModeManagerTest, TracksAFreshTrajectoryAtWallClockTime) {
  modes_.OnTrajectory(Sample("planner_a", kT0, kT0 + 30 * kMs));
  const ReferenceChoice c = modes_.OnState(kT0 + 40 * kMs, kT0 + 40 * kMs, controller_);
  EXPECT_TRUE(c.from_trajectory);
  EXPECT_EQ(modes_.mode(), Mode::kTrajectory);
  EXPECT_EQ(c.trajectory_source, "planner_a");
  EXPECT_EQ(c.trajectory_seq, 7u);
  EXPECT_TRUE(c.reference.inner_loop);
  EXPECT_NEAR(c.reference.x_d(model::kX), 1.0, 1e-12);
  EXPECT_NEAR(c.reference.u_d(0), fan_.HoverInput()(0), 1e-9);
}

TEST_F(ModeManagerTest, StaleTrajectoryFallsBackToHover) {
  // Given a trajectory received at kT0 and no sample since
  modes_.OnTrajectory(Sample("planner_a", kT0, kT0));
  ASSERT_TRUE(modes_.OnState(kT0 + 100 * kMs, kT0 + 100 * kMs, controller_).from_trajectory);
  // When an estimate comes just past the 0.25 s trajectory timeout
  const ReferenceChoice c = modes_.OnState(kT0 + 251 * kMs, kT0 + 251 * kMs, controller_);
  // Then the tracker hovers and says why
  EXPECT_FALSE(c.from_trajectory);
  EXPECT_EQ(modes_.mode(), Mode::kHover);
  ASSERT_TRUE(c.change.has_value());
  EXPECT_EQ(c.change->from, Mode::kTrajectory);
  EXPECT_STREQ(c.change->why, "trajectory stale (no new sample within trajectory_timeout_s)");
}

TEST_F(ModeManagerTest, TrajectoryPastItsHorizonFallsBackToHover) {
  // Given a fresh sample of a plan that started 0.4 s ago with a 0.3 s horizon
  modes_.OnTrajectory(Sample("planner_a", kT0 - 400 * kMs, kT0, 1.0, 0.3));
  const ReferenceChoice c = modes_.OnState(kT0 + kMs, kT0 + kMs, controller_);
  EXPECT_FALSE(c.from_trajectory);
  ASSERT_TRUE(c.change.has_value());
  EXPECT_STREQ(c.change->why, "trajectory past its horizon");
}

TEST_F(ModeManagerTest, APlanDeliveredLongAfterItStartedIsRefusedAndTheCurrentOneKept) {
  // Given the standby's plan being tracked
  modes_.OnTrajectory(Sample("planner_b", kT0, kT0, /*x_m=*/2.0));
  // When the primary's writer delivers, as its link returns, a plan made 2 s earlier
  const TrajectoryUpdate u =
      modes_.OnTrajectory(Sample("planner_a", kT0 - 2000 * kMs, kT0 + 10 * kMs, 1.0, 3.0));
  // Then it is refused, no owner change is counted, and the standby's plan is flown
  EXPECT_TRUE(u.refused);
  EXPECT_DOUBLE_EQ(u.plan_age_ms, 2010.0);
  EXPECT_FALSE(u.owner_changed);
  EXPECT_EQ(modes_.owner_changes(), 0u);
  const ReferenceChoice c = modes_.OnState(kT0 + 20 * kMs, kT0 + 20 * kMs, controller_);
  EXPECT_EQ(c.trajectory_source, "planner_b");
  // and a plan just inside the age limit is taken
  EXPECT_FALSE(modes_.OnTrajectory(Sample("planner_a", kT0 - 450 * kMs, kT0 + 30 * kMs)).refused);
}

TEST_F(ModeManagerTest, NonFiniteTrajectoryFallsBackToHover) {
  TrajectorySample s = Sample("planner_a", kT0, kT0);
  s.spline.outputs[2].coefficients(3) = std::nan("");
  modes_.OnTrajectory(std::move(s));
  const ReferenceChoice c = modes_.OnState(kT0 + kMs, kT0 + kMs, controller_);
  EXPECT_FALSE(c.from_trajectory);
  EXPECT_TRUE(c.reference.x_d.allFinite());
  EXPECT_STREQ(c.change->why, "trajectory evaluates to non-finite values");
}

TEST_F(ModeManagerTest, OwnerChangeMidPlanSwitchesToTheNewOwnersPlanAtOnce) {
  // Given the primary's plan being tracked
  modes_.OnTrajectory(Sample("planner_a", kT0, kT0, /*x_m=*/1.0));
  ASSERT_EQ(modes_.OnState(kT0 + 10 * kMs, kT0 + 10 * kMs, controller_).trajectory_source, "planner_a");
  // When the standby's sample arrives 60 ms later (the deadline handed it ownership)
  const TrajectoryUpdate u = modes_.OnTrajectory(Sample("planner_b", kT0 + 50 * kMs, kT0 + 60 * kMs, 2.0));
  // Then the change is reported with the gap, counted, and the next estimate tracks it
  EXPECT_TRUE(u.owner_changed);
  EXPECT_FALSE(u.first);
  EXPECT_EQ(u.previous_source, "planner_a");
  EXPECT_DOUBLE_EQ(u.since_previous_ms, 60.0);
  EXPECT_EQ(modes_.owner_changes(), 1u);
  const ReferenceChoice c = modes_.OnState(kT0 + 65 * kMs, kT0 + 65 * kMs, controller_);
  EXPECT_EQ(c.trajectory_source, "planner_b");
  EXPECT_NEAR(c.reference.x_d(model::kX), 2.0, 1e-12);
  // and a further sample of the same owner is no change
  EXPECT_FALSE(modes_.OnTrajectory(Sample("planner_b", kT0 + 70 * kMs, kT0 + 80 * kMs)).owner_changed);
  EXPECT_EQ(modes_.owner_changes(), 1u);
}

TEST_F(ModeManagerTest, WatchdogTripsWhenEstimatesStop) {
  std::optional<ModeChange> change;
  // Before any estimate the watchdog stays quiet
  EXPECT_FALSE(modes_.OnWatchdogTick(kT0, &change));
  modes_.OnState(kT0, kT0, controller_);
  // Within the 50 ms state timeout: quiet
  for (int64_t t = 5; t <= 50; t += 5) ASSERT_FALSE(modes_.OnWatchdogTick(kT0 + t * kMs, &change)) << t;
  // Past it: the safe command, the change said once
  EXPECT_TRUE(modes_.OnWatchdogTick(kT0 + 55 * kMs, &change));
  EXPECT_EQ(modes_.mode(), Mode::kWatchdog);
  ASSERT_TRUE(change.has_value());
  EXPECT_STREQ(change->why, "no state estimate within the state timeout");
  change.reset();
  EXPECT_TRUE(modes_.OnWatchdogTick(kT0 + 60 * kMs, &change));
  EXPECT_FALSE(change.has_value());
  // An estimate leaves the watchdog
  const ReferenceChoice c = modes_.OnState(kT0 + 62 * kMs, kT0 + 62 * kMs, controller_);
  EXPECT_EQ(modes_.mode(), Mode::kHover);
  ASSERT_TRUE(c.change.has_value());
  EXPECT_EQ(c.change->from, Mode::kWatchdog);
}

TEST_F(ModeManagerTest, AStallOfTheTrackerItselfIsCreditedToTheStateTimeout) {
  std::optional<ModeChange> change;
  modes_.OnState(kT0, kT0, controller_);
  ASSERT_FALSE(modes_.OnWatchdogTick(kT0 + 5 * kMs, &change));
  // Given the watchdog loop itself held off for 120 ms (110 ms later than it tolerates)
  // When it wakes up 125 ms after the last estimate
  // Then the silence is the tracker's own, not the estimator's: no watchdog
  EXPECT_FALSE(modes_.OnWatchdogTick(kT0 + 125 * kMs, &change));
  // and the credit is the stall's length: quiet while the silence is within 50 + 110 ms...
  for (int64_t t = 130; t <= 160; t += 5) ASSERT_FALSE(modes_.OnWatchdogTick(kT0 + t * kMs, &change)) << t;
  // ...and past it a silent estimator trips the watchdog
  EXPECT_TRUE(modes_.OnWatchdogTick(kT0 + 165 * kMs, &change));
}

TEST(ModeManagerConfigTest, BadConfigIsRefusedNamingTheField) {
  ModeManagerConfig c;
  c.state_timeout_s = 0.0;
  try {
    ModeManager m(model::DuctedFanParams{}, c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("config.state_timeout_s"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace harrier::tracker

namespace harrier::tracker {
namespace {

// Steady flight at v from x = 0: x linear in time, z and theta constant, over [0, T].
TrajectorySample ForwardSample(double v, double horizon_s, int64_t t_start_ns, int64_t received_ns) {
  TrajectorySample s = Sample("planner_a", t_start_ns, received_ns, 0.0, horizon_s);
  // A B-spline reproduces x = v t with its coefficients at the Greville abscissae.
  model::SplineOutput& x = s.spline.outputs[0];
  for (int i = 0; i < x.coefficients.size(); ++i) {
    double g = 0.0;
    for (int k = 1; k < x.order; ++k) g += x.knots_s[static_cast<std::size_t>(i + k)];
    x.coefficients(i) = v * g / (x.order - 1);
  }
  s.spline.outputs[1].coefficients.setConstant(-0.3);
  s.forward_flight = true;
  s.stands_for_s = 2.0;
  return s;
}

TEST_F(ModeManagerTest, ForwardFlightPlanFliesOnSteadilyPastItsHorizon) {
  // Given a 1 s forward flight plan at 2 m/s, its keep-alive still arriving 1.5 s after it started
  ASSERT_FALSE(modes_.OnTrajectory(ForwardSample(2.0, 1.0, kT0, kT0 + 10 * kMs)).refused);
  const TrajectoryUpdate again = modes_.OnTrajectory(ForwardSample(2.0, 1.0, kT0, kT0 + 1500 * kMs));
  // Then the late keep-alive is accepted (within the replan period)
  EXPECT_FALSE(again.refused);
  // and 0.5 s past the horizon the reference is 1 m further on, at the same speed
  const ReferenceChoice c = modes_.OnState(kT0 + 1500 * kMs, kT0 + 1500 * kMs, controller_);
  ASSERT_TRUE(c.from_trajectory);
  EXPECT_TRUE(c.reference.forward_flight);
  EXPECT_NEAR(c.reference.x_d(model::kX), 3.0, 1e-6);
  EXPECT_NEAR(c.reference.x_d(model::kXDot), 2.0, 1e-6);
  // A hover plan that old is refused
  EXPECT_TRUE(modes_.OnTrajectory(Sample("planner_a", kT0, kT0 + 1500 * kMs)).refused);
}

TEST_F(ModeManagerTest, ForwardFlightFallbackHoversWhereTheVehicleIsAtThePlansAltitude) {
  // Given forward flight far from the mission's hover target
  modes_.SetHoverTarget(0.0, 0.0);
  modes_.OnTrajectory(ForwardSample(3.0, 1.0, kT0, kT0));
  ASSERT_TRUE(modes_.OnState(kT0 + 100 * kMs, kT0 + 100 * kMs, controller_).from_trajectory);
  // When the plans stop (no sample within trajectory_timeout_s)
  model::StateVector x_hat = model::StateVector::Zero();
  x_hat(model::kX) = 12.5;
  const ReferenceChoice c = modes_.OnState(kT0 + 400 * kMs, kT0 + 400 * kMs, controller_, &x_hat);
  // Then hover at the vehicle's x and the plan's altitude, not back at the old target
  EXPECT_FALSE(c.from_trajectory);
  EXPECT_DOUBLE_EQ(c.reference.x_d(model::kX), 12.5);
  EXPECT_NEAR(c.reference.x_d(model::kZ), -0.3, 1e-9);
}

}  // namespace
}  // namespace harrier::tracker
