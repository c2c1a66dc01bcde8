#include "harrier/planner/planner_core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "harrier/model/angle.hpp"

namespace harrier::planner {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kEpoch = 1'700'000'000'000'000'000;  // system clock [ns]

const PlannerCore::Serializer kAccept = [](const PlannerSolution&, std::string*) { return true; };

Estimate HoverAt(double x_m, double z_m, int64_t t_ns) {
  Estimate e;
  e.x << x_m, z_m, model::kPi / 2, 0, 0, 0;
  e.sample_time_ns = t_ns;
  return e;
}

MissionInput Hover(double x_m, double z_m) {
  MissionInput m;
  m.has_mission = true;
  m.target = HoverTarget{x_m, z_m};
  return m;
}

MissionInput Forward(double v_mps) {
  MissionInput m = Hover(0.0, 0.0);
  m.forward_flight = true;
  m.command = ForwardFlightCommand{v_mps, 0.0};
  return m;
}

// ModeSelector alone: the validator refuses speeds above 3 m/s.
class ModeSelectorTest : public ::testing::Test {
 protected:
  ModeSelector::Choice Select(const MissionInput& m, const std::string& hover_unavailable = "") {
    return selector_.Select(m, hover_unavailable, [](const ForwardFlightCommand& c) {
      return std::abs(c.velocity_mps) > 3.0 ? std::string("too fast") : std::string();
    });
  }
  ModeSelector selector_;
};

TEST_F(ModeSelectorTest, FollowsTheMissionsMode) {
  EXPECT_FALSE(Select(Hover(0, 0)).forward_flight);
  ModeSelector::Choice c = Select(Forward(2.0));
  EXPECT_TRUE(c.forward_flight);
  EXPECT_TRUE(c.changed);
  EXPECT_DOUBLE_EQ(c.command.velocity_mps, 2.0);
  EXPECT_FALSE(Select(Forward(2.5)).changed);
  c = Select(Hover(0, 0));
  EXPECT_FALSE(c.forward_flight);
  EXPECT_TRUE(c.changed);
}

TEST_F(ModeSelectorTest, ForwardFlightGoesOnWhileHoverIsUnavailable) {
  ASSERT_TRUE(Select(Forward(2.0)).forward_flight);
  const ModeSelector::Choice c = Select(Hover(0, 0), "F_Xb max below the weight");
  EXPECT_TRUE(c.forward_flight);
  EXPECT_FALSE(c.changed);
  EXPECT_DOUBLE_EQ(c.command.velocity_mps, 2.0);
  EXPECT_EQ(c.hover_refused, "F_Xb max below the weight");
  // Hover available again: the mission is flown
  EXPECT_FALSE(Select(Hover(0, 0)).forward_flight);
}

TEST_F(ModeSelectorTest, ARefusedCommandIsNotFlown) {
  // In forward flight: the last command goes on
  ASSERT_TRUE(Select(Forward(2.0)).forward_flight);
  ModeSelector::Choice c = Select(Forward(5.0));
  EXPECT_TRUE(c.forward_flight);
  EXPECT_DOUBLE_EQ(c.command.velocity_mps, 2.0);
  EXPECT_EQ(c.command_refused, "too fast");
  // From hover: hover goes on
  ModeSelector from_hover;
  c = from_hover.Select(Forward(5.0), "", [](const ForwardFlightCommand&) { return std::string("too fast"); });
  EXPECT_FALSE(c.forward_flight);
  EXPECT_FALSE(c.changed);
  EXPECT_EQ(c.command_refused, "too fast");
}

class PlannerCoreTest : public ::testing::Test {
 protected:
  PlannerCoreTest() : core_(PlannerCoreConfig{}, kEpoch, [this] { return clock_ns_; }) {}

  // One loop step k (20 ms apart) from a hover estimate at (x, z) taken 5 ms before it.
  CoreStep StepAt(int k, const MissionInput& mission, double x_m = 0.0, double z_m = 0.0,
                  const PlannerCore::Serializer& serialize = kAccept) {
    const int64_t now = kEpoch + (k + 1) * 20 * kMs;
    clock_ns_ = now;
    return core_.Step(HoverAt(x_m, z_m, now - 5 * kMs), mission, now, serialize);
  }

  int64_t clock_ns_ = kEpoch;
  PlannerCore core_;
};

// A fat-fingered mission is refused before any planner flies it.
TEST(CheckMissionTest, RefusesTargetsAndAltitudesOutsideTheArenaAndBadCommands) {
  const PlannerCoreConfig config;
  EXPECT_EQ(CheckMission(config, MissionInput{}), "");  // none yet
  EXPECT_EQ(CheckMission(config, Hover(-6.0, -0.3)), "");
  EXPECT_NE(CheckMission(config, Hover(1e9, 0.0)).find("target (1e+09, 0) m: outside the arena"),
            std::string::npos);
  EXPECT_NE(CheckMission(config, Hover(0.0, std::nan(""))), "");
  EXPECT_EQ(CheckMission(config, Forward(3.0)), "");
  MissionInput high = Forward(3.0);
  high.command.z_m = 1e9;
  EXPECT_NE(CheckMission(config, high).find("forward flight command: altitude z = 1e+09 m"),
            std::string::npos) << CheckMission(config, high);
  EXPECT_NE(CheckMission(config, Forward(60.0)).find("forward flight command.velocity_mps"),
            std::string::npos);
  PlannerCoreConfig empty;
  empty.arena.x_max_m = empty.arena.x_min_m;
  EXPECT_THROW(PlannerCore(empty, 0, [] { return int64_t{0}; }), std::invalid_argument);
}

TEST_F(PlannerCoreTest, BeforeAnyMissionItHoldsWhereTheVehicleWasFirstSeen) {
  MissionInput none;
  CoreStep step = StepAt(0, none, 0.4, -0.2);
  ASSERT_TRUE(step.hold_target_set);
  EXPECT_DOUBLE_EQ(step.hold_target_set->x_m, 0.4);
  EXPECT_DOUBLE_EQ(step.hold_target_set->z_m, -0.2);
  // The vehicle moves: the hold target stays, said once
  for (int k = 1; k < 4; ++k) step = StepAt(k, none, 0.5, -0.2);
  EXPECT_FALSE(step.hold_target_set);
  ASSERT_EQ(step.step.outcome, StepOutcome::kPublish) << step.step.solution.message;
  const model::SplineTrajectory& t = step.step.solution.trajectory;
  // The plan heads back toward 0.4 and stops short of it (a 3 s horizon from 0.1 m off
  // ends at ~0.46); one toward the mission's default target at 0 passes 0.4 (~0.33).
  const double end = t.EvaluateOutput(0, t.horizon_s, 0)(0);
  std::printf("hold plan ends at x %.4f m\n", end);
  EXPECT_GT(end, 0.4);
  EXPECT_LT(end, 0.5);
}

TEST_F(PlannerCoreTest, ReadyAfterTheWarmUpAndNotWhileFailing) {
  CoreStep step;
  for (int k = 0; k < 3; ++k) step = StepAt(k, Hover(0, 0));
  ASSERT_EQ(step.step.outcome, StepOutcome::kPublish);
  EXPECT_TRUE(core_.ready());
  EXPECT_TRUE(step.ready_changed);
  EXPECT_FALSE(StepAt(3, Hover(0, 0)).ready_changed);
  // A plan the message cannot carry is a failed solve: not ready
  const PlannerCore::Serializer refuse = [](const PlannerSolution&, std::string* e) {
    *e = "too many coefficients";
    return false;
  };
  step = StepAt(4, Hover(0, 0), 0.0, 0.0, refuse);
  EXPECT_EQ(step.step.outcome, StepOutcome::kFailed);
  EXPECT_NE(step.step.solution.message.find("too many coefficients"), std::string::npos);
  EXPECT_FALSE(core_.ready());
  EXPECT_TRUE(step.ready_changed);
  // Injected failures: every solve fails, and the feasibility watch does not count them
  EXPECT_TRUE(core_.SetInjectedFailure(true));
  for (int k = 5; k < 12; ++k) EXPECT_EQ(StepAt(k, Hover(0, 0)).step.outcome, StepOutcome::kFailed);
  EXPECT_FALSE(core_.feasibility().unflyable());
}

TEST_F(PlannerCoreTest, ACustomizationIsAppliedToBothProblemsOrRefusedWhole) {
  ASSERT_EQ(StepAt(0, Hover(0, 0)).step.outcome, StepOutcome::kWarmingUp);
  model::Customization c;
  c.version = 1;
  c.fxb_bounds = model::InputBounds{0.0, 8.0};
  PlannerCustomizationOutcome o = core_.OnCustomization(c, HoverAt(0, 0, kEpoch));
  ASSERT_EQ(o.kind, PlannerCustomizationOutcome::Kind::kApplied) << o.reason;
  EXPECT_EQ(core_.customization_version(), 1u);
  EXPECT_DOUBLE_EQ(core_.hover().mpc_config().fxb_max_n, 8.0);
  EXPECT_DOUBLE_EQ(core_.forward().config().mpc.fxb_max_n, 8.0);
  EXPECT_EQ(core_.OnCustomization(c, HoverAt(0, 0, kEpoch)).kind, PlannerCustomizationOutcome::Kind::kSame);
  // A keep-out circle around the vehicle: refused, version 1 stays with its bounds
  model::Customization around = c;
  around.version = 2;
  around.circles.push_back({0.0, 0.0, 0.5});
  o = core_.OnCustomization(around, HoverAt(0, 0, kEpoch));
  EXPECT_EQ(o.kind, PlannerCustomizationOutcome::Kind::kRefused);
  EXPECT_FALSE(o.reason.empty());
  EXPECT_EQ(core_.customization_version(), 1u);
  EXPECT_DOUBLE_EQ(core_.hover().mpc_config().fxb_max_n, 8.0);
  ASSERT_TRUE(core_.in_force());
  EXPECT_TRUE(core_.in_force()->circles.empty());
}

TEST_F(PlannerCoreTest, VersionsOnlyIncreaseAndEachMeansOneContent) {
  ASSERT_EQ(StepAt(0, Hover(0, 0)).step.outcome, StepOutcome::kWarmingUp);
  model::Customization c;
  c.version = 5;
  c.fxb_bounds = model::InputBounds{0.0, 8.0};
  ASSERT_EQ(core_.OnCustomization(c, HoverAt(0, 0, kEpoch)).kind, PlannerCustomizationOutcome::Kind::kApplied);
  model::Customization other = c;
  other.fxb_bounds = model::InputBounds{0.0, 6.0};
  for (uint32_t version : {5u, 3u, 0u}) {
    other.version = version;
    const PlannerCustomizationOutcome o = core_.OnCustomization(other, HoverAt(0, 0, kEpoch));
    EXPECT_EQ(o.kind, PlannerCustomizationOutcome::Kind::kRefused) << version;
    EXPECT_FALSE(o.reason.empty()) << version;
  }
  EXPECT_EQ(core_.customization_version(), 5u);
  EXPECT_DOUBLE_EQ(core_.hover().mpc_config().fxb_max_n, 8.0);
  other.version = 6;
  EXPECT_EQ(core_.OnCustomization(other, HoverAt(0, 0, kEpoch)).kind, PlannerCustomizationOutcome::Kind::kApplied);
  EXPECT_DOUBLE_EQ(core_.hover().mpc_config().fxb_max_n, 6.0);
}

TEST_F(PlannerCoreTest, ARefusedForwardCommandFromHoverKeepsTheHoverInForce) {
  // Hovering at (0.4, 0), a forward flight command beyond the forward problem's speed limit
  // whose mission carries the console's default target (0, 0)
  for (int k = 0; k < 3; ++k) ASSERT_FALSE(StepAt(k, Hover(0.4, 0.0), 0.45).mode.forward_flight);
  MissionInput too_fast = Forward(1e3);
  too_fast.target = HoverTarget{0.0, 0.0};
  const CoreStep step = StepAt(3, too_fast, 0.45);
  EXPECT_FALSE(step.mode.forward_flight);
  EXPECT_FALSE(step.mode.command_refused.empty());
  ASSERT_EQ(step.step.outcome, StepOutcome::kPublish) << step.step.solution.message;
  // The plan still heads for 0.4 (from 0.45: it ends between them), not for 0
  const model::SplineTrajectory& t = step.step.solution.trajectory;
  const double end = t.EvaluateOutput(0, t.horizon_s, 0)(0);
  EXPECT_GT(end, 0.4);
  EXPECT_LT(end, 0.45);
}

// Forward flight does not enforce keep-out regions or altitude limits: it refuses them while
// it flies, and does not start while they are in force.
TEST_F(PlannerCoreTest, RegionsAndForwardFlightExcludeEachOther) {
  for (int k = 0; k < 3; ++k) ASSERT_FALSE(StepAt(k, Hover(0.0, 0.0)).mode.forward_flight);
  // In forward flight, a circle ahead is refused with the reason
  CoreStep step;
  for (int k = 3; k < 8 && !step.mode.forward_flight; ++k) step = StepAt(k, Forward(2.0));
  ASSERT_TRUE(step.mode.forward_flight);
  model::Customization circle;
  circle.version = 1;
  circle.circles = {{3.0, 0.0, 0.3}};
  PlannerCustomizationOutcome o = core_.OnCustomization(circle, HoverAt(0, 0, kEpoch));
  EXPECT_EQ(o.kind, PlannerCustomizationOutcome::Kind::kRefused);
  EXPECT_NE(o.reason.find("enforced in hover only"), std::string::npos) << o.reason;
  EXPECT_EQ(core_.customization_version(), 0u);
  // In hover the same region is applied; then forward flight waits, and a forward mission is
  // refused with the reason
  for (int k = 8; k < 12; ++k) step = StepAt(k, Hover(0.0, 0.0));
  ASSERT_FALSE(step.mode.forward_flight);
  circle.version = 2;
  ASSERT_EQ(core_.OnCustomization(circle, HoverAt(0, 0, kEpoch)).kind,
            PlannerCustomizationOutcome::Kind::kApplied);
  step = StepAt(12, Forward(2.0));
  EXPECT_FALSE(step.mode.forward_flight);
  EXPECT_NE(step.mode.command_refused.find("clear them to fly forward"), std::string::npos)
      << step.mode.command_refused;
  EXPECT_NE(CheckMission(PlannerCoreConfig{}, Forward(2.0), &*core_.in_force()).find("version 2 has them"),
            std::string::npos);
  EXPECT_EQ(CheckMission(PlannerCoreConfig{}, Hover(0.0, 0.0), &*core_.in_force()), "");
  // Cleared, forward flight goes
  model::Customization cleared;
  cleared.version = 3;
  ASSERT_EQ(core_.OnCustomization(cleared, HoverAt(0, 0, kEpoch)).kind,
            PlannerCustomizationOutcome::Kind::kApplied);
  EXPECT_TRUE(StepAt(13, Forward(2.0)).mode.forward_flight);
}

TEST_F(PlannerCoreTest, AForwardCommandWithNoPlanFoundFromHoverIsGivenUp) {
  CoreStep step;
  for (int k = 0; k < 3; ++k) step = StepAt(k, Hover(0, 0));
  ASSERT_EQ(step.step.outcome, StepOutcome::kPublish);  // warmed up
  // Every forward plan fails its publish check (as plans for an unflyable command would)
  const PlannerCore::Serializer refuse = [](const PlannerSolution&, std::string* e) {
    *e = "refused";
    return false;
  };
  const int attempts = PlannerCoreConfig{}.forward.max_attempts;
  for (int k = 3; k < 3 + attempts; ++k) {
    step = StepAt(k, Forward(2.0), 0.0, 0.0, refuse);
    ASSERT_TRUE(step.mode.forward_flight) << k;
    ASSERT_EQ(step.step.outcome, StepOutcome::kFailed) << k;
  }
  EXPECT_TRUE(step.forward_abandoned);
  EXPECT_FALSE(core_.forward_flight());
  // The same command again: refused, hover flies on; another one is tried.
  step = StepAt(3 + attempts, Forward(2.0));
  EXPECT_FALSE(step.mode.forward_flight);
  EXPECT_NE(step.mode.command_refused.find("given up"), std::string::npos) << step.mode.command_refused;
  EXPECT_NE(step.step.outcome, StepOutcome::kFailed);
  EXPECT_TRUE(StepAt(4 + attempts, Forward(1.0)).mode.forward_flight);
}

// Plausibility before physics: bounds the actuator cannot have and typos of the model.
TEST(PlausibleCustomizationTest, BoundsOnlyNarrowAndTheModelStaysNearTheConfiguredOne) {
  const HoverMpcConfig base = PlannerCoreConfig{}.hover.mpc;
  const auto reason = [&](auto set) {
    model::Customization c;
    c.version = 1;
    set(&c);
    return PlausibleCustomization(base, c);
  };
  EXPECT_NE(reason([](model::Customization* c) { c->fxb_bounds = model::InputBounds{-100, 100}; })
                .find("fxb_bounds [-100, 100] N: outside the configured"),
            std::string::npos);
  EXPECT_NE(reason([&](model::Customization* c) { c->fxb_bounds = model::InputBounds{0, base.fxb_max_n + 0.5}; }), "");
  EXPECT_EQ(reason([](model::Customization* c) { c->fxb_bounds = model::InputBounds{0, 5}; }), "");
  const double m = base.params.mass_kg;
  EXPECT_NE(reason([&](model::Customization* c) { c->mass_kg = 10 * m; }).find("mass_kg"), std::string::npos);
  EXPECT_NE(reason([&](model::Customization* c) { c->mass_kg = 1.6 * m; }), "");
  EXPECT_EQ(reason([&](model::Customization* c) { c->mass_kg = 1.15 * m; }), "");  // a payload
  EXPECT_NE(reason([&](model::Customization* c) { c->mg_eff_n = 250 * base.params.mg_eff_n; }), "");
  EXPECT_NE(reason([&](model::Customization* c) { c->inertia_kg_m2 = 0.1 * base.params.inertia_kg_m2; }), "");
  // Cost weights: a decade or two is a mission, 1e6 or 0 a typo or the term removed
  EXPECT_EQ(reason([&](model::Customization* c) {
              c->q_diag = base.q_diag;
              (*c->q_diag)(0) /= 10;  // the cost_change scenario's x weight
            }),
            "");
  EXPECT_NE(reason([&](model::Customization* c) { c->q_diag = base.q_diag * 1e6; }).find("q_diag[0] = "),
            std::string::npos);
  EXPECT_NE(reason([&](model::Customization* c) { c->r_diag = Eigen::Vector2d(1e6, 1e6); }).find("r_diag[0]"),
            std::string::npos);
  EXPECT_NE(reason([](model::Customization* c) { c->clf_gamma = 0.0; }).find("clf_gamma = 0: not within"),
            std::string::npos);
  EXPECT_NE(reason([](model::Customization* c) { c->clf_gamma = 1e6; }), "");
  EXPECT_EQ(reason([&](model::Customization* c) { c->clf_gamma = 2 * base.clf_gamma; }), "");
  EXPECT_EQ(reason([&](model::Customization* c) { c->horizon_s = 0.5 * base.horizon_s; }), "");
  EXPECT_NE(reason([](model::Customization* c) { c->horizon_s = 30.0; }).find("horizon_s = 30 s: not within"),
            std::string::npos);
}

TEST_F(PlannerCoreTest, InHoverAConditionWithoutHoverIsRefused) {
  model::Customization weak;
  weak.version = 1;
  weak.fxb_bounds = model::InputBounds{0.0, 0.8 * PlannerCoreConfig{}.hover.mpc.params.mg_eff_n};
  const PlannerCustomizationOutcome o = core_.OnCustomization(weak, HoverAt(0, 0, kEpoch));
  EXPECT_EQ(o.kind, PlannerCustomizationOutcome::Kind::kRefused);
  EXPECT_EQ(core_.customization_version(), 0u);
  EXPECT_TRUE(core_.hover_unavailable().empty());
}

}  // namespace
}  // namespace harrier::planner
