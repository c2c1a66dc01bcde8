#include "harrier/planner/forward_flight_planner.hpp"

#include <gtest/gtest.h>

#include "harrier/model/angle.hpp"

namespace harrier::planner {
namespace {

constexpr int64_t kS = 1'000'000'000;
constexpr int64_t kEpoch = 1'700'000'000'000'000'000;

Estimate HoverAt(int64_t t_ns) {
  Estimate e;
  e.x << 0, 0, model::kPi / 2, 0, 0, 0;
  e.sample_time_ns = t_ns;
  return e;
}

const RecedingHorizonPlanner::PublishCheck kAccept = [](const PlannerSolution&, std::string*) { return true; };

TEST(ForwardFlightPlannerTest, ReplansEveryPeriodAndAtOnceOnANewCommand) {
  ForwardFlightPlanner p(ForwardFlightPlannerConfig{}, kEpoch);
  const ForwardFlightCommand cmd{2.0, 0.0};
  // The first step solves and publishes
  EXPECT_EQ(p.Step(HoverAt(kEpoch), cmd, kEpoch, kAccept).outcome, StepOutcome::kPublish);
  // Within the 2 s period nothing is due
  EXPECT_EQ(p.Step(HoverAt(kEpoch + kS), cmd, kEpoch + kS, kAccept).outcome, StepOutcome::kNotDue);
  // A new command is solved at once
  const ForwardFlightCommand faster{3.0, 0.0};
  EXPECT_EQ(p.Step(HoverAt(kEpoch + kS), faster, kEpoch + kS, kAccept).outcome, StepOutcome::kPublish);
  // and the period runs from that plan
  EXPECT_EQ(p.Step(HoverAt(kEpoch + 2 * kS), faster, kEpoch + 2 * kS, kAccept).outcome, StepOutcome::kNotDue);
  EXPECT_EQ(p.Step(HoverAt(kEpoch + 3 * kS), faster, kEpoch + 3 * kS, kAccept).outcome, StepOutcome::kPublish);
  EXPECT_EQ(p.counters().published, 3u);
}

TEST(ForwardFlightPlannerTest, AFailedSolveKeepsThePlanAndRetriesAtTheNextEstimate) {
  ForwardFlightPlanner p(ForwardFlightPlannerConfig{}, kEpoch);
  const ForwardFlightCommand cmd{2.0, 0.0};
  ASSERT_EQ(p.Step(HoverAt(kEpoch), cmd, kEpoch, kAccept).outcome, StepOutcome::kPublish);
  // When the publish check refuses the next plan
  const RecedingHorizonPlanner::PublishCheck refuse = [](const PlannerSolution&, std::string* e) {
    *e = "F_Xb above its bound";
    return false;
  };
  const PlanStep failed = p.Step(HoverAt(kEpoch + 2 * kS), cmd, kEpoch + 2 * kS, refuse);
  // Then the failure is reported, the plan in force stands, and the next estimate retries
  EXPECT_EQ(failed.outcome, StepOutcome::kFailed);
  EXPECT_NE(failed.solution.message.find("F_Xb above its bound"), std::string::npos);
  EXPECT_FALSE(failed.stop_keepalive());
  const int64_t next = kEpoch + 2 * kS + 5'000'000;
  EXPECT_EQ(p.Step(HoverAt(next), cmd, next, kAccept).outcome, StepOutcome::kPublish);
  // An injected failure hands over: the keep-alive stops
  p.SetInjectedFailure(true);
  const PlanStep injected = p.Step(HoverAt(next + kS), cmd, next + kS, kAccept);
  EXPECT_EQ(injected.outcome, StepOutcome::kFailed);
  EXPECT_TRUE(injected.stop_keepalive());
}

TEST(ForwardFlightPlannerTest, StaleEstimatesAreNotSolved) {
  ForwardFlightPlanner p(ForwardFlightPlannerConfig{}, kEpoch);
  EXPECT_EQ(p.Step(HoverAt(kEpoch), {1.0, 0.0}, kEpoch + kS / 2, kAccept).outcome,
            StepOutcome::kStaleEstimate);
  EXPECT_EQ(p.Step(std::nullopt, {1.0, 0.0}, kEpoch, kAccept).outcome, StepOutcome::kNoEstimate);
}

}  // namespace
}  // namespace harrier::planner

namespace harrier::planner {
namespace {

TEST(ForwardFlightPlannerTest, ACommandWhoseSolvesKeepFailingIsGivenUpAndTheSpeedHeld) {
  ForwardFlightPlannerConfig config;
  config.max_attempts = 2;
  ForwardFlightPlanner p(config, kEpoch);
  ASSERT_EQ(p.Step(HoverAt(kEpoch), {1.0, 0.0}, kEpoch, kAccept).outcome, StepOutcome::kPublish);
  // When every plan toward 3 m/s is refused
  const RecedingHorizonPlanner::PublishCheck refuse_fast = [](const PlannerSolution& s, std::string* e) {
    const double v_end = s.trajectory.EvaluateOutput(0, s.trajectory.horizon_s, 1)(1);
    *e = "too fast";
    return v_end < 2.0;
  };
  int64_t t = kEpoch + 10'000'000;
  EXPECT_EQ(p.Step(HoverAt(t), {3.0, 0.0}, t, refuse_fast).outcome, StepOutcome::kFailed);
  EXPECT_FALSE(p.unreachable());
  t += 10'000'000;
  EXPECT_EQ(p.Step(HoverAt(t), {3.0, 0.0}, t, refuse_fast).outcome, StepOutcome::kFailed);
  // Then after max_attempts it is given up, and the next step plans for 1 m/s again
  ASSERT_TRUE(p.unreachable());
  EXPECT_EQ(p.unreachable()->velocity_mps, 3.0);
  t += 10'000'000;
  EXPECT_EQ(p.Step(HoverAt(t), {3.0, 0.0}, t, refuse_fast).outcome, StepOutcome::kPublish);
  EXPECT_EQ(p.last_command().velocity_mps, 1.0);
  // A new command is tried again
  t += 10'000'000;
  EXPECT_EQ(p.Step(HoverAt(t), {1.5, 0.0}, t, refuse_fast).outcome, StepOutcome::kPublish);
  EXPECT_FALSE(p.unreachable());
}

}  // namespace
}  // namespace harrier::planner
