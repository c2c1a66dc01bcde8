#include "harrier/planner/receding_horizon_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "harrier/model/angle.hpp"

namespace harrier::planner {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kEpoch = 1'700'000'000'000'000'000;  // system clock [ns]

class RecedingHorizonPlannerTest : public ::testing::Test {
 protected:
  RecedingHorizonPlannerTest() : planner_(Config(), kEpoch, [this] { return clock_ns_; }) {}

  static RecedingHorizonConfig Config() {
    RecedingHorizonConfig c;  // warm-up 3, estimates at most 100 ms old, results 350 ms
    return c;
  }

  // One loop step 20 ms after the previous one, from an estimate 1 m off the target taken
  // 5 ms before the step; the solve's result is `result_delay_ns` after the estimate.
  PlanStep StepAt(int k, int64_t result_delay_ns = 10 * kMs,
                  const RecedingHorizonPlanner::PublishCheck& check = nullptr) {
    const int64_t now = kEpoch + (k + 1) * 20 * kMs;
    const int64_t t0 = now - 5 * kMs;
    clock_ns_ = t0 + result_delay_ns;
    model::StateVector x;
    x << 1.0, 0.0, model::kPi / 2, 0.0, 0.0, 0.0;
    return planner_.Step(Estimate{x, t0}, HoverTarget{0.0, 0.0}, now, check);
  }

  int64_t clock_ns_ = kEpoch;
  RecedingHorizonPlanner planner_;
};

TEST_F(RecedingHorizonPlannerTest, NothingIsSolvedWithoutAFreshEstimate) {
  EXPECT_EQ(planner_.Step(std::nullopt, HoverTarget{}, kEpoch, nullptr).outcome,
            StepOutcome::kNoEstimate);
  // Given an estimate 101 ms old (max_state_age_s = 0.1)
  const PlanStep step =
      planner_.Step(Estimate{model::StateVector::Zero(), kEpoch}, HoverTarget{}, kEpoch + 101 * kMs, nullptr);
  EXPECT_EQ(step.outcome, StepOutcome::kStaleEstimate);
  EXPECT_EQ(planner_.counters().skipped_stale, 1u);
  EXPECT_EQ(planner_.counters().solves, 0u);
}

TEST_F(RecedingHorizonPlannerTest, PublishesOnlyAfterTheWarmUp) {
  // The first two converged solves warm up; the third publishes, and says so once
  for (int k = 0; k < 2; ++k) {
    const PlanStep step = StepAt(k);
    ASSERT_TRUE(step.solution.ok()) << step.solution.message;
    EXPECT_EQ(step.outcome, StepOutcome::kWarmingUp) << k;
    EXPECT_FALSE(planner_.publishing());
  }
  PlanStep step = StepAt(2);
  EXPECT_EQ(step.outcome, StepOutcome::kPublish);
  EXPECT_TRUE(step.started_publishing);
  EXPECT_TRUE(planner_.publishing());
  step = StepAt(3);
  EXPECT_EQ(step.outcome, StepOutcome::kPublish);
  EXPECT_FALSE(step.started_publishing);
  EXPECT_EQ(planner_.counters().published, 2u);
  // The plan starts at the estimate's time, and the newest one is kept for the input tie
  EXPECT_EQ(step.t0_ns, kEpoch + 4 * 20 * kMs - 5 * kMs);
  ASSERT_TRUE(planner_.last_plan().has_value());
  EXPECT_DOUBLE_EQ(planner_.last_plan()->cost, step.solution.cost);
}

TEST_F(RecedingHorizonPlannerTest, AnInjectedFailurePublishesNothingUntilSolvesConvergeAgain) {
  for (int k = 0; k < 3; ++k) StepAt(k);
  ASSERT_TRUE(planner_.publishing());
  // When failures are injected
  EXPECT_TRUE(planner_.SetInjectedFailure(true));
  EXPECT_FALSE(planner_.SetInjectedFailure(true));
  PlanStep step = StepAt(3);
  // Then nothing is published and the keep-alive must stop
  EXPECT_EQ(step.outcome, StepOutcome::kFailed);
  EXPECT_TRUE(step.stop_keepalive());
  EXPECT_EQ(planner_.counters().failures, 1u);
  EXPECT_EQ(StepAt(4).outcome, StepOutcome::kFailed);
  // and once they stop, a planner that was publishing publishes its next converged solve
  EXPECT_TRUE(planner_.SetInjectedFailure(false));
  EXPECT_EQ(StepAt(5).outcome, StepOutcome::kPublish);
  EXPECT_EQ(planner_.counters().failures, 2u);
}

TEST_F(RecedingHorizonPlannerTest, FailuresDuringTheWarmUpRestartIt) {
  StepAt(0);
  StepAt(1);
  planner_.SetInjectedFailure(true);
  EXPECT_EQ(StepAt(2).outcome, StepOutcome::kFailed);
  planner_.SetInjectedFailure(false);
  // Two converged solves before the failure do not count
  EXPECT_EQ(StepAt(3).outcome, StepOutcome::kWarmingUp);
  EXPECT_EQ(StepAt(4).outcome, StepOutcome::kWarmingUp);
  EXPECT_EQ(StepAt(5).outcome, StepOutcome::kPublish);
}

TEST_F(RecedingHorizonPlannerTest, AStalledLoopWarmsUpAgain) {
  for (int k = 0; k < 3; ++k) StepAt(k);
  ASSERT_TRUE(planner_.publishing());
  // A short pause is nothing; a 0.6 s one (a SIGSTOP, the process starved) is a stall
  EXPECT_FALSE(planner_.OnLoopStart(0.4));
  EXPECT_TRUE(planner_.publishing());
  EXPECT_TRUE(planner_.OnLoopStart(0.6));
  EXPECT_FALSE(planner_.publishing());
  EXPECT_EQ(StepAt(3).outcome, StepOutcome::kWarmingUp);
}

TEST_F(RecedingHorizonPlannerTest, AResultThatArrivesTooLateIsDroppedNotCountedAsAFailure) {
  for (int k = 0; k < 3; ++k) StepAt(k);
  ASSERT_TRUE(planner_.publishing());
  // Given a converged solve whose result is 400 ms older than its estimate when done (the
  // process was stopped mid-solve; the limit is 100 + 250 ms)
  const PlanStep step = StepAt(3, 400 * kMs);
  // Then it is dropped, stops the keep-alive and the publishing, and is no failure
  EXPECT_TRUE(step.solution.ok());
  EXPECT_EQ(step.outcome, StepOutcome::kDroppedStale);
  EXPECT_TRUE(step.stop_keepalive());
  EXPECT_FALSE(planner_.publishing());
  EXPECT_EQ(planner_.counters().dropped_stale, 1u);
  EXPECT_EQ(planner_.counters().failures, 0u);
  // A result just inside the limit is not
  EXPECT_EQ(StepAt(4, 340 * kMs).outcome, StepOutcome::kWarmingUp);
}

TEST_F(RecedingHorizonPlannerTest, APlanThePublishCheckRefusesIsAFailure) {
  const RecedingHorizonPlanner::PublishCheck refuse = [](const PlannerSolution&, std::string* e) {
    *e = "too many coefficients";
    return false;
  };
  const PlanStep step = StepAt(0, 10 * kMs, refuse);
  EXPECT_EQ(step.outcome, StepOutcome::kFailed);
  EXPECT_EQ(step.solution.message, "publish check: too many coefficients");
  EXPECT_FALSE(step.solution.ok());
  EXPECT_EQ(planner_.counters().failures, 1u);
  EXPECT_FALSE(planner_.last_plan().has_value());
}

TEST(RecedingHorizonConfigTest, BadConfigIsRefusedNamingTheField) {
  RecedingHorizonConfig c;
  c.max_state_age_s = -1.0;
  try {
    RecedingHorizonPlanner p(c, 0, [] { return int64_t{0}; });
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("config.max_state_age_s"), std::string::npos) << e.what();
  }
  c = RecedingHorizonConfig{};
  c.mpc.horizon_s = 0.0;
  EXPECT_THROW(RecedingHorizonPlanner(c, 0, [] { return int64_t{0}; }), std::invalid_argument);
}

TEST(KeepAliveTest, RepublishesEveryPeriodUntilThePlanIsTooOld) {
  KeepAlive k(0.020, 0.250);
  EXPECT_FALSE(k.Due(0));  // nothing published yet
  k.Published(/*plan_t0_ns=*/0, /*now_ns=*/10 * kMs);
  EXPECT_FALSE(k.Due(29 * kMs));
  EXPECT_TRUE(k.Due(30 * kMs));
  EXPECT_FALSE(k.Due(31 * kMs));
  EXPECT_TRUE(k.Due(50 * kMs));
  // A plan more than 250 ms old: the solver is stuck, so let the deadline hand over
  EXPECT_FALSE(k.Due(251 * kMs));
  EXPECT_FALSE(k.active());
  EXPECT_EQ(k.republished(), 2u);
}

TEST(KeepAliveTest, AForwardFlightPlanIsSentForItsExtraAge) {
  // Given a plan that stands 3 s longer (a forward flight plan's replan period and budgets)
  KeepAlive k(0.020, 0.250);
  k.Published(0, 10 * kMs, /*extra_age_s=*/3.0);
  // Then it is still sent 3 s on, and not past 3.25 s
  EXPECT_TRUE(k.Due(3000 * kMs));
  EXPECT_FALSE(k.Due(3251 * kMs));
  EXPECT_FALSE(k.active());
  // and the next hover plan has the hover age again
  k.Published(4000 * kMs, 4000 * kMs);
  EXPECT_FALSE(k.Due(4251 * kMs));
}

TEST(KeepAliveTest, StopEndsTheRepublishing) {
  KeepAlive k;
  k.Published(0, 0);
  k.Stop();
  EXPECT_FALSE(k.Due(100 * kMs));
  k.Published(100 * kMs, 100 * kMs);
  EXPECT_TRUE(k.Due(120 * kMs));
}

}  // namespace
}  // namespace harrier::planner
