#include "harrier/tracker/arming_gate.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace harrier::tracker {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kT0 = 1'700'000'000'000'000'000;

ArmingGateConfig TwoPlanners() {
  ArmingGateConfig c;
  c.min_ready_planners = 2;
  return c;
}

TEST(ArmingGateTest, WithoutPlannersToWaitForItIsArmedAtOnce) {
  ArmingGate gate{ArmingGateConfig{}};
  EXPECT_TRUE(gate.Armed(kT0));
  EXPECT_EQ(gate.WaitingFor(kT0), "");
}

TEST(ArmingGateTest, ArmsOnlyOnceBothPlannersAreReadyAndAPlanHasArrived) {
  ArmingGate gate(TwoPlanners());
  // Given the primary ready and the standby still warming up
  gate.OnPlannerStatus("planner_a", true, kT0);
  gate.OnPlannerStatus("planner_b", false, kT0);
  gate.OnTrajectory();
  // Then not armed, and the log says who it waits for
  EXPECT_FALSE(gate.Armed(kT0 + kMs));
  EXPECT_EQ(gate.WaitingFor(kT0 + kMs), "1 of 2 planners ready (planner_a); planner_b warming up");
  // When the standby reports ready: armed
  gate.OnPlannerStatus("planner_b", true, kT0 + 50 * kMs);
  EXPECT_TRUE(gate.Armed(kT0 + 50 * kMs));
  EXPECT_EQ(gate.Ready(kT0 + 50 * kMs).size(), 2u);
  // and it stays armed whatever the planners do next
  gate.OnPlannerStatus("planner_a", false, kT0 + 60 * kMs);
  EXPECT_TRUE(gate.Armed(kT0 + 10'000 * kMs));
}

TEST(ArmingGateTest, ReadyPlannersWithoutATrajectoryDoNotArm) {
  ArmingGate gate(TwoPlanners());
  gate.OnPlannerStatus("planner_a", true, kT0);
  gate.OnPlannerStatus("planner_b", true, kT0);
  EXPECT_FALSE(gate.Armed(kT0));
  EXPECT_EQ(gate.WaitingFor(kT0), "2 of 2 planners ready (planner_a, planner_b); no trajectory yet");
  gate.OnTrajectory();
  EXPECT_TRUE(gate.Armed(kT0));
}

TEST(ArmingGateTest, AStatusHeardTooLongAgoDoesNotCount) {
  ArmingGate gate(TwoPlanners());
  gate.OnTrajectory();
  gate.OnPlannerStatus("planner_a", true, kT0);
  gate.OnPlannerStatus("planner_b", true, kT0 + 400 * kMs);
  // planner_a's ready status is 600 ms old: over the 0.5 s status timeout
  EXPECT_FALSE(gate.Armed(kT0 + 600 * kMs));
  EXPECT_EQ(gate.WaitingFor(kT0 + 600 * kMs), "1 of 2 planners ready (planner_b); planner_a silent");
}

TEST(ArmingGateTest, RefusesABadConfig) {
  ArmingGateConfig c;
  c.min_ready_planners = -1;
  EXPECT_THROW(ArmingGate{c}, std::invalid_argument);
  c = ArmingGateConfig{};
  c.status_timeout_s = 0.0;
  EXPECT_THROW(ArmingGate{c}, std::invalid_argument);
}

}  // namespace
}  // namespace harrier::tracker
