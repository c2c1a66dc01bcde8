#include "harrier/io_bridge/plant_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "harrier/model/angle.hpp"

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

CommandGateConfig GateConfig(bool hold_initial = true, bool hover_hold = false) {
  CommandGateConfig c;
  c.command_timeout_s = 0.05;
  c.safe_command = model::InputVector(4.0, 0.0);
  c.hold_until_first_command = hold_initial;
  if (hover_hold) c.hold = HoverHoldConfig{};
  return c;
}

// The newest command as the inbox holds it.
CommandGate::Received At(int64_t last_rx_ns, const model::InputVector& u, bool released = false) {
  return {last_rx_ns, u, released};
}

constexpr double kPlantT = 1.0;  // plant time of the updates that need none in particular [s]

TEST(CommandGateTest, HoldsThePlantUntilTheFirstCommand) {
  CommandGate gate(GateConfig());
  CommandGate::Output out = gate.Update(kT0, 0, kPlantT, At(0, model::InputVector::Zero()));
  EXPECT_FALSE(out.armed);
  EXPECT_EQ(out.rung, Rung::kHeld);
  EXPECT_FALSE(out.changed_from.has_value());
  // When the first command arrives, the plant goes live with it
  out = gate.Update(kT0 + kMs, 0, kPlantT, At(kT0 + kMs, model::InputVector(5.0, 0.5)));
  EXPECT_TRUE(out.armed);
  EXPECT_TRUE(out.just_armed);
  EXPECT_EQ(out.rung, Rung::kCommand);
  EXPECT_EQ(out.command, model::InputVector(5.0, 0.5));
  EXPECT_FALSE(gate.Update(kT0 + 2 * kMs, 0, kPlantT, At(kT0 + kMs, model::InputVector(5.0, 0.5))).just_armed);
}

TEST(CommandGateTest, WithoutAHoverHoldAMissedDeadlineAppliesTheSafeCommandUntilCommandsResume) {
  CommandGate gate(GateConfig());
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, kPlantT, At(kT0, u));
  // Within the 50 ms timeout: the newest command
  EXPECT_EQ(gate.Update(kT0 + 50 * kMs, 0, kPlantT, At(kT0, u)).command, u);
  // Past it: the safe command, entered once
  CommandGate::Output out = gate.Update(kT0 + 51 * kMs, 0, kPlantT, At(kT0, u));
  EXPECT_EQ(out.command, model::InputVector(4.0, 0.0));
  EXPECT_EQ(out.rung, Rung::kSafe);
  EXPECT_EQ(out.changed_from, Rung::kCommand);
  EXPECT_EQ(out.silence_ns, 51 * kMs);
  EXPECT_FALSE(gate.Update(kT0 + 60 * kMs, 0, kPlantT, At(kT0, u)).changed_from.has_value());
  EXPECT_EQ(gate.safe_entries(), 1u);
  // A new command leaves it
  out = gate.Update(kT0 + 61 * kMs, 0, kPlantT, At(kT0 + 61 * kMs, u));
  EXPECT_EQ(out.command, u);
  EXPECT_EQ(out.changed_from, Rung::kSafe);
  EXPECT_FALSE(gate.safe_active());
}

// A gate with a hover hold whose estimator has fused 0.2 s of a vehicle hovering at
// (0.3, 0.1), the last measurement at plant time 0.2 s.
CommandGate WarmHoldGate() {
  CommandGate gate(GateConfig(true, /*hover_hold=*/true));
  for (int k = 0; k <= 40; ++k) gate.OnMeasurement(0.005 * k, model::PositionVector(0.3, 0.1, model::kPi / 2));
  return gate;
}

TEST(CommandGateTest, AMissedDeadlineHandsThePlantToTheHoverHoldWhereItIs) {
  CommandGate gate = WarmHoldGate();
  const model::InputVector u(4.0, 0.0);  // the hover input: the vehicle is at rest
  gate.Update(kT0, 0, 0.2, At(kT0, u));
  // Past the timeout: the hold, engaged at the estimate's position, flying the hover input
  // there (the vehicle is at rest on its hold point)
  CommandGate::Output out = gate.Update(kT0 + 51 * kMs, 0, 0.2, At(kT0, u));
  EXPECT_EQ(out.rung, Rung::kHold);
  EXPECT_EQ(out.changed_from, Rung::kCommand);
  ASSERT_NE(gate.hold(), nullptr);
  EXPECT_NEAR(gate.hold()->hold_x_m(), 0.3, 1e-3);
  EXPECT_NEAR(gate.hold()->hold_z_m(), 0.1, 1e-3);
  EXPECT_NEAR(out.command(0), 4.0, 0.05);
  EXPECT_NEAR(out.command(1), 0.0, 0.05);
  EXPECT_FALSE(gate.safe_active());
  EXPECT_EQ(gate.hold_entries(), 1u);
  // Commands that return take the plant back at once
  const model::InputVector next(5.0, 0.5);
  out = gate.Update(kT0 + 60 * kMs, 0, 0.21, At(kT0 + 60 * kMs, next));
  EXPECT_EQ(out.rung, Rung::kCommand);
  EXPECT_EQ(out.changed_from, Rung::kHold);
  EXPECT_EQ(out.command, next);
}

TEST(CommandGateTest, AReleaseHandsThePlantToTheHoldBeforeTheTimeout) {
  CommandGate gate = WarmHoldGate();
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, 0.2, At(kT0, u));
  // The tracker released control 1 ms after its last command: the hold at once
  const CommandGate::Output out = gate.Update(kT0 + kMs, 0, 0.2, At(kT0, u, /*released=*/true));
  EXPECT_EQ(out.rung, Rung::kHold);
  EXPECT_NE(out.command, u);
}

TEST(CommandGateTest, TheSafeCommandOnlyWhenTheHoldsMeasurementsAreGoneToo) {
  CommandGate gate = WarmHoldGate();
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, 0.2, At(kT0, u));
  EXPECT_EQ(gate.Update(kT0 + 51 * kMs, 0, 0.25, At(kT0, u)).rung, Rung::kHold);
  // No measurement fused for over the hold's 0.3 s: the open-loop safe command
  CommandGate::Output out = gate.Update(kT0 + 400 * kMs, 0, 0.51, At(kT0, u));
  EXPECT_EQ(out.rung, Rung::kSafe);
  EXPECT_EQ(out.changed_from, Rung::kHold);
  EXPECT_EQ(out.command, model::InputVector(4.0, 0.0));
  // Measurements again: the hold again, engaged anew
  gate.OnMeasurement(0.52, model::PositionVector(0.3, 0.1, model::kPi / 2));
  out = gate.Update(kT0 + 410 * kMs, 0, 0.52, At(kT0, u));
  EXPECT_EQ(out.rung, Rung::kHold);
  EXPECT_EQ(out.changed_from, Rung::kSafe);
  EXPECT_EQ(gate.hold_entries(), 2u);
  EXPECT_EQ(gate.safe_entries(), 1u);
}

TEST(CommandGateTest, AStallOfTheBridgeItselfIsCredited) {
  CommandGate gate(GateConfig());
  const model::InputVector u(5.0, 0.5);
  gate.Update(kT0, 0, kPlantT, At(kT0, u));
  // Given io_bridge's loop held off 80 ms: the newest command is 81 ms old when it wakes
  // Then that is the bridge's stall, not the tracker's silence: no safe command
  EXPECT_FALSE(gate.Update(kT0 + 81 * kMs, 80 * kMs, kPlantT, At(kT0, u)).changed_from.has_value());
  EXPECT_FALSE(gate.safe_active());
  // and once the credit (one timeout after the stall) has run out, silence trips it
  EXPECT_EQ(gate.Update(kT0 + 140 * kMs, 0, kPlantT, At(kT0, u)).rung, Rung::kSafe);
}

TEST(CommandGateTest, WithoutHoldingTheInitialStateTheSafeCommandAppliesUntilTheFirstCommand) {
  CommandGate gate(GateConfig(/*hold_initial=*/false));
  const CommandGate::Output out = gate.Update(kT0, 0, kPlantT, At(0, model::InputVector::Zero()));
  EXPECT_TRUE(out.armed);
  EXPECT_EQ(out.command, model::InputVector(4.0, 0.0));
}

TEST(CommandGateTest, RefusesABadConfig) {
  CommandGateConfig c = GateConfig();
  c.command_timeout_s = -1.0;
  EXPECT_THROW(CommandGate{c}, std::invalid_argument);
  // The ladder: the hold's estimate must outlive a command timeout
  c = GateConfig(true, true);
  c.hold->measurement_timeout_s = c.command_timeout_s;
  EXPECT_THROW(CommandGate{c}, std::invalid_argument);
}

TEST(ClassifyCommandTest, RefusesNonFiniteAndStaleCommands) {
  const model::InputVector u(5.0, 0.5);
  const int64_t max_age = 120 * kMs;
  const CommandInForce none;
  EXPECT_EQ(ClassifyCommand(u, false, kT0, kT0 + 2 * kMs, max_age, none), CommandVerdict::kAccept);
  EXPECT_EQ(ClassifyCommand(u, false, kT0, kT0 + 120 * kMs, max_age, none), CommandVerdict::kAccept);
  // Computed from a measurement older than the command timeout: a writer's history
  // delivered after a cut
  EXPECT_EQ(ClassifyCommand(u, false, kT0, kT0 + 121 * kMs, max_age, none), CommandVerdict::kStale);
  EXPECT_EQ(ClassifyCommand(model::InputVector(std::nan(""), 0.0), false, kT0, kT0, max_age, none),
            CommandVerdict::kNonFinite);
}

// Every command must come from one of this plant's measurements: no stamp, or a stamp the
// plant has not reached, is no provenance (a probe, another vehicle's chain, a forged or
// replayed sample, a host whose clock runs ahead).
TEST(ClassifyCommandTest, RefusesCommandsWithoutAStampOrStampedAheadOfThePlant) {
  const model::InputVector u(5.0, 0.5);
  const int64_t max_age = 120 * kMs;
  const CommandInForce none;
  for (const int64_t stamp : {int64_t{0}, int64_t{-1}, std::numeric_limits<int64_t>::min()}) {
    EXPECT_EQ(ClassifyCommand(u, false, stamp, kT0, max_age, none), CommandVerdict::kUnstamped)
        << stamp;
    EXPECT_EQ(ClassifyCommand(u, true, stamp, kT0, max_age, none), CommandVerdict::kUnstamped)
        << stamp;
  }
  EXPECT_EQ(ClassifyCommand(u, false, kT0 + kMaxStampLeadNs, kT0, max_age, none),
            CommandVerdict::kAccept);
  for (const int64_t lead : {kMaxStampLeadNs + 1, int64_t{3600} * 1'000'000'000}) {
    EXPECT_EQ(ClassifyCommand(u, false, kT0 + lead, kT0, max_age, none), CommandVerdict::kFuture)
        << lead;
  }
  EXPECT_EQ(ClassifyCommand(u, false, std::numeric_limits<int64_t>::max(), kT0, max_age, none),
            CommandVerdict::kFuture);
}

// A release stands for "no estimate since the one behind my last command": it counts only
// from the writer of the command in force, and only when it is no older than that command.
TEST(ClassifyCommandTest, AReleaseCountsOnlyFromTheWriterInForceAndNotFromItsPast) {
  const model::InputVector hover(4.0, 0.0);
  const int64_t max_age = 120 * kMs;
  const int64_t stamp = kT0 - 5 * kMs;
  const CommandInForce in_force{true, stamp, true};
  // Late by design (the tracker waits its state timeout): not stale
  EXPECT_EQ(ClassifyCommand(hover, true, stamp, kT0 + 500 * kMs, max_age, in_force),
            CommandVerdict::kRelease);
  EXPECT_EQ(ClassifyCommand(model::InputVector(std::nan(""), std::nan("")), true, stamp,
                            kT0 + 65 * kMs, max_age, in_force),
            CommandVerdict::kRelease);
  // Held back in a writer's history: older than the command in force
  EXPECT_EQ(ClassifyCommand(hover, true, stamp - kMs, kT0 + 65 * kMs, max_age, in_force),
            CommandVerdict::kReleaseIgnored);
  // Another writer's
  const CommandInForce other{true, stamp, false};
  EXPECT_EQ(ClassifyCommand(hover, true, stamp, kT0 + 65 * kMs, max_age, other),
            CommandVerdict::kReleaseIgnored);
  // Nothing to release yet
  EXPECT_EQ(ClassifyCommand(hover, true, stamp, kT0, max_age, CommandInForce{}),
            CommandVerdict::kReleaseIgnored);
  // A release from the future is no release
  EXPECT_EQ(ClassifyCommand(hover, true, kT0 + 10 * kMs, kT0, max_age, in_force),
            CommandVerdict::kFuture);
}

}  // namespace
}  // namespace harrier::io_bridge
