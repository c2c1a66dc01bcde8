#include "harrier/tracker/tracker.hpp"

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
TrajectorySample HoverPlan(const std::string& source, int64_t t_start_ns, double x_m) {
  const model::BSplineSpec spec{5, 4, 4};
  std::vector<double> knots = model::MakeClampedKnots(spec);
  for (double& k : knots) k *= 2.0;
  TrajectorySample s;
  s.spline.horizon_s = 2.0;
  for (double value : {x_m, 0.0, kPi / 2}) {
    s.spline.outputs.push_back({spec.order, knots, Eigen::VectorXd::Constant(spec.NumCoefficients(), value)});
  }
  s.t_start_ns = t_start_ns;
  s.received_ns = t_start_ns;
  s.source = source;
  s.seq = 1;
  return s;
}

EstimateSample Estimate(double x_m, double z_m, int64_t t_ns) {
  return {model::DuctedFan::HoverState(x_m, z_m), t_ns, t_ns - 2 * kMs};
}

TrackerNodeConfig Config() {
  TrackerNodeConfig c;
  c.modes.state_timeout_s = 0.06;
  c.target_x_m = 0.0;
  c.target_z_m = 0.0;
  return c;
}

TEST(TrackerTest, NoCommandUntilTheReadyPlannersAndTheOwnersPlan) {
  TrackerNodeConfig config = Config();
  config.arming.min_ready_planners = 2;
  Tracker tracker(config);
  EXPECT_FALSE(tracker.OnEstimate(Estimate(0, 0, kT0), kT0, kT0));
  EXPECT_FALSE(tracker.OnWatchdogTick(kT0 + 500 * kMs));  // not armed: no release either
  tracker.OnPlannerStatus({"planner_a", 20, true, 0, kT0}, true);
  tracker.OnPlannerStatus({"planner_b", 10, true, 0, kT0}, true);
  EXPECT_FALSE(tracker.OnEstimate(Estimate(0, 0, kT0 + kMs), kT0 + kMs, kT0 + kMs));
  EXPECT_NE(tracker.WaitingFor(kT0 + kMs), "");
  tracker.OnTrajectory(HoverPlan("planner_a", kT0, 0.0));
  const auto first = tracker.OnEstimate(Estimate(0, 0, kT0 + 2 * kMs), kT0 + 2 * kMs, kT0 + 2 * kMs);
  ASSERT_TRUE(first);
  EXPECT_TRUE(first->first);
  EXPECT_EQ(first->mode, Mode::kTrajectory);
  EXPECT_EQ(first->trajectory_source, "planner_a");
  const auto second = tracker.OnEstimate(Estimate(0, 0, kT0 + 7 * kMs), kT0 + 7 * kMs, kT0 + 7 * kMs);
  ASSERT_TRUE(second);
  EXPECT_FALSE(second->first);
  EXPECT_EQ(tracker.stats().commands, 2u);
}

TEST(TrackerTest, SilenceReleasesControlAndTheNextEstimateTakesItBack) {
  Tracker tracker(Config());
  tracker.OnTrajectory(HoverPlan("planner_b", kT0, 0.1));
  const auto c = tracker.OnEstimate(Estimate(0.1, 0, kT0), kT0, kT0);
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->release);
  EXPECT_EQ(c->mode, Mode::kTrajectory);
  EXPECT_EQ(c->trajectory_source, "planner_b");
  EXPECT_EQ(c->measurement_stamp_ns, kT0 - 2 * kMs);
  // Within the state timeout nothing; past it a release naming the last command's measurement
  EXPECT_FALSE(tracker.OnWatchdogTick(kT0 + 5 * kMs));
  std::optional<PlantCommand> release;
  for (int64_t t = kT0 + 10 * kMs; t <= kT0 + 70 * kMs && !release; t += 5 * kMs) {
    release = tracker.OnWatchdogTick(t);
  }
  ASSERT_TRUE(release);
  EXPECT_TRUE(release->release);
  EXPECT_EQ(release->mode, Mode::kWatchdog);
  ASSERT_TRUE(release->change);
  EXPECT_EQ(release->measurement_stamp_ns, kT0 - 2 * kMs);
  EXPECT_EQ(release->trajectory_source, "planner_b");  // the traces attribute it to its owner
  EXPECT_EQ(release->trajectory_seq, 1u);
  EXPECT_TRUE(release->x_d.array().isNaN().all());
  EXPECT_EQ(tracker.stats().releases, 1u);
  const int64_t back = kT0 + 100 * kMs;
  const auto resumed = tracker.OnEstimate(Estimate(0.1, 0, back), back, back);
  ASSERT_TRUE(resumed);
  EXPECT_NE(resumed->mode, Mode::kWatchdog);
  ASSERT_TRUE(resumed->change);
  EXPECT_EQ(resumed->change->from, Mode::kWatchdog);
}

TEST(TrackerTest, CommandsStayWithinTheActuatorLimits) {
  Tracker tracker(Config());
  const TrackerConfig& law = tracker.controller().config();
  // A vehicle 40 m off and tumbling asks for far more than the actuators give.
  EstimateSample e = Estimate(-40.0, 0.9, kT0);
  e.x_hat(model::kTheta) = 0.1;
  e.x_hat(model::kThetaDot) = 8.0;
  const auto c = tracker.OnEstimate(e, kT0, kT0);
  ASSERT_TRUE(c);
  EXPECT_TRUE((c->u.array() >= law.u_min.array()).all());
  EXPECT_TRUE((c->u.array() <= law.u_max.array()).all());
  EXPECT_TRUE(c->u(0) == law.u_min(0) || c->u(0) == law.u_max(0) || c->u(1) == law.u_min(1) ||
              c->u(1) == law.u_max(1));
}

TEST(TrackerTest, AConditionRebuildsTheLawWithTheTighterBounds) {
  Tracker tracker(Config());
  ASSERT_TRUE(tracker.OnEstimate(Estimate(0, 0, kT0), kT0, kT0));
  const double configured_fxb_max = tracker.controller().config().u_max(0);
  const double configured_fzb_min = tracker.controller().config().u_min(1);
  model::Customization c;
  c.version = 1;
  c.fxb_bounds = model::InputBounds{0.0, configured_fxb_max - 2.0};   // tighter
  c.fzb_bounds = model::InputBounds{configured_fzb_min - 5.0, 2.0};   // wider below
  const CustomizationOutcome o = tracker.OnCustomization(c);
  EXPECT_EQ(o.kind, CustomizationOutcome::Kind::kRebuilt) << o.reason;
  EXPECT_EQ(o.in_force, 1u);
  EXPECT_DOUBLE_EQ(tracker.controller().config().u_max(0), configured_fxb_max - 2.0);
  EXPECT_DOUBLE_EQ(tracker.controller().config().u_min(1), configured_fzb_min);  // the actuator's
  EXPECT_DOUBLE_EQ(tracker.controller().config().u_max(1), 2.0);
  // The same version again: nothing
  EXPECT_EQ(tracker.OnCustomization(c).kind, CustomizationOutcome::Kind::kSame);
}

// One decision per version: the tracker takes a version only once the owning planner has
// it in force, so one the planners refuse (a weight the actuator cannot hold) never is.
TEST(TrackerTest, FollowsTheVersionTheOwningPlannerHasInForce) {
  Tracker tracker(Config());
  ASSERT_TRUE(tracker.OnEstimate(Estimate(0, 0, kT0), kT0, kT0));
  model::Customization heavy;
  heavy.version = 1;
  heavy.mass_kg = 2.4;
  model::Customization absurd;
  absurd.version = 2;
  absurd.mg_eff_n = 1000.0;
  EXPECT_FALSE(tracker.OnCustomizationReceived(heavy, "", kT0));  // held, not in force
  EXPECT_EQ(tracker.customization().version, 0u);
  const auto adopted = tracker.OnPlannerStatus({"planner_a", 20, true, 1, kT0 + kMs}, true);
  ASSERT_TRUE(adopted);
  EXPECT_EQ(adopted->kind, CustomizationOutcome::Kind::kRebuilt) << adopted->reason;
  EXPECT_EQ(tracker.customization().version, 1u);
  // The planners refuse version 2: they keep reporting 1, and so the tracker keeps 1.
  EXPECT_FALSE(tracker.OnCustomizationReceived(absurd, "", kT0 + 2 * kMs));
  EXPECT_FALSE(tracker.OnPlannerStatus({"planner_a", 20, true, 1, kT0 + 3 * kMs}, true));
  EXPECT_EQ(tracker.customization().version, 1u);
  // A weaker planner's word does not count while the owner publishes.
  model::Customization lighter = heavy;
  lighter.version = 3;
  lighter.mass_kg = 2.0;
  tracker.OnCustomizationReceived(lighter, "", kT0 + 4 * kMs);
  EXPECT_FALSE(tracker.OnPlannerStatus({"planner_b", 10, true, 3, kT0 + 4 * kMs}, true));
  EXPECT_EQ(tracker.customization().version, 1u);
}

TEST(TrackerTest, AloneItRefusesVersionsThatDoNotIncrease) {
  TrackerNodeConfig config = Config();
  config.customization_from_planners = false;
  Tracker tracker(config);
  ASSERT_TRUE(tracker.OnEstimate(Estimate(0, 0, kT0), kT0, kT0));
  model::Customization c;
  c.version = 5;
  c.mass_kg = 2.4;
  ASSERT_TRUE(tracker.OnCustomizationReceived(c, "", kT0));
  EXPECT_EQ(tracker.customization().version, 5u);
  EXPECT_FALSE(tracker.OnCustomizationReceived(c, "", kT0));  // a repeat: nothing to say
  model::Customization other = c;
  other.mass_kg = 2.0;
  const auto same_number = tracker.OnCustomizationReceived(other, "", kT0);
  ASSERT_TRUE(same_number);
  EXPECT_EQ(same_number->kind, CustomizationOutcome::Kind::kRefused);
  other.version = 3;
  const auto lower = tracker.OnCustomizationReceived(other, "", kT0);
  ASSERT_TRUE(lower);
  EXPECT_EQ(lower->kind, CustomizationOutcome::Kind::kRefused);
  EXPECT_NE(lower->reason.find("below 5"), std::string::npos) << lower->reason;
  EXPECT_EQ(tracker.customization().version, 5u);
}

TEST(TrackerTest, AMissionOnlyVersionKeepsTheLaw) {
  Tracker tracker(Config());
  model::Customization heavy;
  heavy.version = 1;
  heavy.mass_kg = tracker.config().params.mass_kg * 1.1;
  heavy.mg_eff_n = tracker.config().params.mg_eff_n * 1.1;
  ASSERT_EQ(tracker.OnCustomization(heavy).kind, CustomizationOutcome::Kind::kRebuilt);
  const TwoDofController* law = &tracker.controller();
  model::Customization weights = heavy;  // the whole set of overrides: the condition too
  weights.version = 2;
  weights.q_diag = (Eigen::Matrix<double, 6, 1>() << 8, 15, 4, 1, 3, 0.3).finished();
  const CustomizationOutcome o = tracker.OnCustomization(weights);
  EXPECT_EQ(o.kind, CustomizationOutcome::Kind::kKept);
  EXPECT_EQ(&tracker.controller(), law);
  EXPECT_EQ(tracker.customization().version, 2u);
}

TEST(TrackerTest, ARefusedVersionLeavesThePreviousInForce) {
  Tracker tracker(Config());
  model::Customization damaged;
  damaged.version = 1;
  damaged.fxb_bounds = model::InputBounds{0.0, 10.0};
  ASSERT_EQ(tracker.OnCustomization(damaged).kind, CustomizationOutcome::Kind::kRebuilt);
  // Thrust below the weight: no law can hover
  model::Customization too_weak;
  too_weak.version = 2;
  too_weak.fxb_bounds = model::InputBounds{0.0, 0.5 * tracker.config().params.mg_eff_n};
  CustomizationOutcome o = tracker.OnCustomization(too_weak);
  EXPECT_EQ(o.kind, CustomizationOutcome::Kind::kRefused);
  EXPECT_FALSE(o.reason.empty());
  EXPECT_EQ(o.in_force, 1u);
  EXPECT_DOUBLE_EQ(tracker.controller().config().u_max(0), 10.0);
  // Invalid on its own rules, and one that could not be converted
  model::Customization negative;
  negative.version = 3;
  negative.mass_kg = -1.0;
  o = tracker.OnCustomization(negative);
  EXPECT_EQ(o.kind, CustomizationOutcome::Kind::kRefused);
  EXPECT_NE(o.reason.find("mass"), std::string::npos) << o.reason;
  model::Customization garbled;
  garbled.version = 4;
  o = tracker.OnCustomization(garbled, "q_diag: 5 values, expected 6");
  EXPECT_EQ(o.kind, CustomizationOutcome::Kind::kRefused);
  EXPECT_EQ(o.reason, "q_diag: 5 values, expected 6");
  EXPECT_EQ(tracker.customization().version, 1u);
}

TEST(TrackerTest, AKeepOutRegionAroundTheVehicleIsRefused) {
  Tracker tracker(Config());
  ASSERT_TRUE(tracker.OnEstimate(Estimate(1.0, 0.2, kT0), kT0, kT0));
  model::Customization c;
  c.version = 1;
  c.circles.push_back({1.0, 0.2, 0.5});
  EXPECT_EQ(tracker.OnCustomization(c).kind, CustomizationOutcome::Kind::kRefused);
}

TEST(TrackerTest, TheAltitudeIntegralRestartsOnEveryModeChange) {
  TrackerNodeConfig config = Config();
  config.integral.ki_n_per_m_s = 2.0;
  Tracker tracker(config);
  // 10 cm below the target for a second of hover: the integral builds
  int64_t t = kT0;
  for (int i = 0; i < 200; ++i, t += 5 * kMs) ASSERT_TRUE(tracker.OnEstimate(Estimate(0, 0.1, t), t, t));
  EXPECT_GT(tracker.stats().integral_force_n, 0.1);
  // A trajectory takes over: the mode changes and the integral starts from zero
  tracker.OnTrajectory(HoverPlan("planner_a", t, 0.0));
  const auto c = tracker.OnEstimate(Estimate(0, 0.1, t), t, t);
  ASSERT_TRUE(c && c->change);
  EXPECT_EQ(c->mode, Mode::kTrajectory);
  EXPECT_LT(std::abs(tracker.stats().integral_force_n), 0.01);
}

// A fat-fingered mission is not chased by the hover fallback: the target stays.
TEST(TrackerTest, AMissionTargetOutsideTheArenaIsRefused) {
  Tracker tracker(Config());
  ASSERT_EQ(tracker.SetHoverTarget(1.0, -0.3), "");
  const std::string far = tracker.SetHoverTarget(1e9, 0.0);
  EXPECT_NE(far.find("outside the arena"), std::string::npos) << far;
  EXPECT_NE(tracker.SetHoverTarget(0.0, 22.0), "");
  EXPECT_DOUBLE_EQ(tracker.target_x_m(), 1.0);
  TrackerNodeConfig bad = Config();
  bad.target_x_m = 0.0;
  bad.target_z_m = 5.0;  // below the stand's end
  EXPECT_THROW(Tracker{bad}, std::invalid_argument);
  bad = Config();
  bad.arena.z_max_m = bad.arena.z_min_m;
  EXPECT_THROW(Tracker{bad}, std::invalid_argument);
}

TEST(TrackerTest, StaleAndNonFiniteInputsAreRefusedAndCounted) {
  Tracker tracker(Config());
  EXPECT_NE(tracker.SetHoverTarget(std::nan(""), 0.0), "");
  EXPECT_DOUBLE_EQ(tracker.target_x_m(), 0.0);
  // A plan that started a second before it arrived (held back in a writer during a cut)
  TrajectorySample old = HoverPlan("planner_a", kT0 - 1000 * kMs, 0.0);
  old.received_ns = kT0;
  EXPECT_TRUE(tracker.OnTrajectory(old).refused);
  tracker.OnTrajectoryRefused();
  EXPECT_EQ(tracker.stats().trajectories_refused, 2u);
  const auto c = tracker.OnEstimate(Estimate(0, 0, kT0), kT0, kT0);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->mode, Mode::kHover);  // the old plan was not flown
}

TEST(TrackerTest, ABadConfigIsRefusedAtConstruction) {
  TrackerNodeConfig config = Config();
  config.modes.state_timeout_s = -1.0;
  EXPECT_THROW(Tracker{config}, std::invalid_argument);
  config = Config();
  config.integral.max_force_n = -1.0;
  EXPECT_THROW(Tracker{config}, std::invalid_argument);
}

}  // namespace
}  // namespace harrier::tracker
