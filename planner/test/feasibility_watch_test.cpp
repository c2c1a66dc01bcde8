#include "harrier/planner/feasibility_watch.hpp"

#include <gtest/gtest.h>

namespace harrier::planner {
namespace {

TEST(FeasibilityWatchTest, FailuresAfterAChangeWithNoConvergedSolveMakeItUnflyable) {
  FeasibilityWatch w(3);
  // Failures before any change are not a change's fault
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(w.Solved(false, "time limit"));
  w.Applied(4);
  EXPECT_FALSE(w.Solved(false, "a"));
  EXPECT_FALSE(w.Solved(false, "b"));
  EXPECT_TRUE(w.Solved(false, "QP infeasible"));
  EXPECT_TRUE(w.unflyable());
  EXPECT_EQ(w.version(), 4u);
  EXPECT_EQ(w.reason(), "QP infeasible");
  // A converged solve clears it
  EXPECT_TRUE(w.Solved(true, ""));
  EXPECT_EQ(w.version(), 0u);
  EXPECT_EQ(w.reason(), "");
}

TEST(FeasibilityWatchTest, AChangeThatHasFlownIsNotBlamedForLaterFailures) {
  FeasibilityWatch w(2);
  w.Applied(1);
  w.Solved(true, "");
  for (int i = 0; i < 10; ++i) w.Solved(false, "time limit");
  EXPECT_FALSE(w.unflyable());
  w.Applied(2);  // a new version starts counting again
  w.Solved(false, "x");
  EXPECT_TRUE(w.Solved(false, "y"));
  EXPECT_EQ(w.version(), 2u);
}

}  // namespace
}  // namespace harrier::planner
