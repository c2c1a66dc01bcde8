#include "harrier/planner/plan_gate.hpp"

#include <gtest/gtest.h>

namespace harrier::planner {
namespace {

PlannerSolution Converged() {
  PlannerSolution s;
  s.status = ntg::NtgStatus::kConverged;
  return s;
}

TEST(PlanGateTest, InjectedFailureFailsEvenAConvergedPlan) {
  PlannerSolution s = Converged();
  int asked = 0;
  const PublishCheck check = [&](const PlannerSolution&, std::string*) { return ++asked > 0; };
  EXPECT_FALSE(PassGate(true, check, false, &s));
  EXPECT_EQ(s.status, ntg::NtgStatus::kNumericalFailure);
  EXPECT_EQ(s.message, "injected failure");
  EXPECT_EQ(asked, 0);
}

TEST(PlanGateTest, TheCheckRefusesWithItsReasonAndIsAskedOnlyWhenItMatters) {
  int asked = 0;
  const PublishCheck refuse = [&](const PlannerSolution&, std::string* e) {
    ++asked;
    *e = "F_Xb leaves its bounds";
    return false;
  };
  PlannerSolution s = Converged();
  EXPECT_FALSE(PassGate(false, refuse, false, &s));
  EXPECT_EQ(s.message, "publish check: F_Xb leaves its bounds");
  EXPECT_EQ(asked, 1);
  PlannerSolution passed = Converged();
  EXPECT_TRUE(PassGate(false, refuse, true, &passed));  // checked before: not again
  EXPECT_EQ(asked, 1);
  PlannerSolution failed;
  failed.status = ntg::NtgStatus::kMaxIterations;
  failed.message = "outer iterations exhausted";
  EXPECT_FALSE(PassGate(false, refuse, false, &failed));  // a failed solve is not checked
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(failed.message, "outer iterations exhausted");
  PlannerSolution unchecked = Converged();
  EXPECT_TRUE(PassGate(false, PublishCheck{}, false, &unchecked));
}

TEST(PlanGateTest, AnEstimateOlderThanTheLimitIsTooOld) {
  EXPECT_FALSE(TooOld(1000, 1100, 100));
  EXPECT_TRUE(TooOld(1000, 1101, 100));
}

}  // namespace
}  // namespace harrier::planner
