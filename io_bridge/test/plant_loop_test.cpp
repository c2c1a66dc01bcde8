#include "harrier/io_bridge/plant_loop.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace harrier::io_bridge {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // system clock [ns]
constexpr int64_t kPeriod = kMs;                     // 1 kHz integration

TEST(CatchUpStepperTest, OnTimeWakeUpsTakeOneStepEach) {
  CatchUpStepper s(kPeriod, 200, 0);
  for (int k = 0; k < 5; ++k) {
    const int64_t now = (k + 1) * kPeriod;  // woken at the next tick's due time
    EXPECT_EQ(s.LatenessNs(now), 0);
    const CatchUpStepper::Steps steps = s.Owed(now);
    EXPECT_EQ(steps.count, 1);
    EXPECT_FALSE(steps.paused);
    s.Stepped();
  }
  EXPECT_EQ(s.tick(), 5);
  EXPECT_EQ(s.NextWakeNs(), 6 * kPeriod);
}

TEST(CatchUpStepperTest, ALateWakeUpIsMadeUpWithExtraSteps) {
  // Given tick 0 done and the loop held off until 12.5 periods in
  CatchUpStepper s(kPeriod, 200, 0);
  s.Owed(kPeriod);
  s.Stepped();
  const int64_t now = 12 * kPeriod + kPeriod / 2;
  // Then the wake-up is 10.5 periods late and owes 11 steps, the plant time kept locked
  EXPECT_EQ(s.LatenessNs(now), 10 * kPeriod + kPeriod / 2);
  const CatchUpStepper::Steps steps = s.Owed(now);
  EXPECT_EQ(steps.count, 11);
  EXPECT_FALSE(steps.paused);
  for (int64_t k = 0; k < steps.count; ++k) s.Stepped();
  EXPECT_EQ(s.tick(), 12);
  EXPECT_EQ(s.ScheduleShiftNs(), 0);
}

TEST(CatchUpStepperTest, AStallBeyondTheCatchUpLimitPausesThePlant) {
  // Given a limit of 200 steps and a 500 ms stall
  CatchUpStepper s(kPeriod, 200, 0);
  const CatchUpStepper::Steps steps = s.Owed(500 * kPeriod);
  // Then the plant pauses for the stall, takes one step, and the schedule moves on
  EXPECT_TRUE(steps.paused);
  EXPECT_EQ(steps.count, 1);
  EXPECT_EQ(steps.stalled_ns, 500 * kPeriod);
  EXPECT_EQ(s.pauses(), 1u);
  EXPECT_EQ(s.ScheduleShiftNs(), 499 * kPeriod);
  s.Stepped();
  // so the next wake-up is due one period later, not 499 steps of catch-up
  EXPECT_EQ(s.NextWakeNs(), 501 * kPeriod);
  EXPECT_EQ(s.Owed(501 * kPeriod).count, 1);
}

TEST(CatchUpStepperTest, RefusesABadPeriod) {
  EXPECT_THROW(CatchUpStepper(0, 200, 0), std::invalid_argument);
  EXPECT_THROW(CatchUpStepper(kPeriod, 0, 0), std::invalid_argument);
}

CommandGateConfig GateConfig(bool hold = true) {
  CommandGateConfig c;
  c.command_timeout_s = 0.05;
  c.safe_command = model::InputVector(4.0, 0.0);
  c.hold_until_first_command = hold;
  return c;
}

TEST(CommandGateTest, HoldsThePlantUntilTheFirstCommand) {
  CommandGate gate(GateConfig());
  CommandGate::Output out = gate.Update(kT0, 0, 0, model::InputVector::Zero());
  EXPECT_FALSE(out.armed);
  EXPECT_FALSE(out.safe_changed.has_value());
  // When the first command arrives, the plant goes live with it
  out = gate.Update(kT0 + kMs, 0, kT0 + kMs, model::InputVector(5.0, 0.5));
  EXPECT_TRUE(out.armed);
  EXPECT_TRUE(out.just_armed);
  EXPECT_EQ(out.command, model::InputVector(5.0, 0.5));
  EXPECT_FALSE(gate.Update(kT0 + 2 * kMs, 0, kT0 + kMs, model::InputVector(5.0, 0.5)).just_armed);
}

TEST(CommandGateTest, AMissedCommandDeadlineAppliesTheSafeCommandUntilCommandsResume) {
  CommandGate gate(GateConfig());
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, kT0, u);
  // Within the 50 ms timeout: the newest command
  EXPECT_EQ(gate.Update(kT0 + 50 * kMs, 0, kT0, u).command, u);
  // Past it: the safe command, entered once
  CommandGate::Output out = gate.Update(kT0 + 51 * kMs, 0, kT0, u);
  EXPECT_EQ(out.command, model::InputVector(4.0, 0.0));
  ASSERT_TRUE(out.safe_changed.has_value());
  EXPECT_TRUE(*out.safe_changed);
  EXPECT_EQ(out.silence_ns, 51 * kMs);
  EXPECT_FALSE(gate.Update(kT0 + 60 * kMs, 0, kT0, u).safe_changed.has_value());
  EXPECT_EQ(gate.safe_entries(), 1u);
  // A new command leaves it
  out = gate.Update(kT0 + 61 * kMs, 0, kT0 + 61 * kMs, u);
  EXPECT_EQ(out.command, u);
  ASSERT_TRUE(out.safe_changed.has_value());
  EXPECT_FALSE(*out.safe_changed);
  EXPECT_FALSE(gate.safe_active());
}

TEST(CommandGateTest, AStallOfTheBridgeItselfIsCredited) {
  CommandGate gate(GateConfig());
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, kT0, u);
  // Given io_bridge's loop held off 80 ms: the newest command is 81 ms old when it wakes
  // Then that is the bridge's stall, not the tracker's silence: no safe command
  EXPECT_FALSE(gate.Update(kT0 + 81 * kMs, 80 * kMs, kT0, u).safe_changed.has_value());
  EXPECT_FALSE(gate.safe_active());
  // and once the credit (one timeout after the stall) has run out, silence trips it
  EXPECT_TRUE(gate.Update(kT0 + 140 * kMs, 0, kT0, u).safe_changed.value_or(false));
}

TEST(CommandGateTest, WithoutHoldTheSafeCommandAppliesUntilTheFirstCommand) {
  CommandGate gate(GateConfig(/*hold=*/false));
  const CommandGate::Output out = gate.Update(kT0, 0, 0, model::InputVector::Zero());
  EXPECT_TRUE(out.armed);
  EXPECT_EQ(out.command, model::InputVector(4.0, 0.0));
}

TEST(CommandGateTest, RefusesABadConfig) {
  CommandGateConfig c = GateConfig();
  c.command_timeout_s = -1.0;
  EXPECT_THROW(CommandGate{c}, std::invalid_argument);
}

}  // namespace
}  // namespace harrier::io_bridge
