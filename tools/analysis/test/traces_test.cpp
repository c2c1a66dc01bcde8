#include "harrier/analysis/traces.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "harrier/model/angle.hpp"

namespace harrier::analysis {
namespace {

using model::kPi;

// Commands at 200 Hz from t0_ms to before t1_ms, from `source`'s plan (mode trajectory).
void Add(std::vector<CommandRow>* rows, int t0_ms, int t1_ms, const std::string& source,
         int mode = 1) {
  for (int ms = t0_ms; ms < t1_ms; ms += 5) rows->push_back({1e-3 * ms, mode, source});
}

TruthRow Row(double t, double x, double z, double theta, Guard guard = Guard::kCommand) {
  TruthRow r;
  r.t_s = t;
  r.q = {x, z, theta, 0, 0, 0};
  r.armed = true;
  r.guard = guard;
  return r;
}

// The primary killed at 5 s, its plan flown until switch_ms, the standby's after.
SwitchResult KilledPrimaryFlownUntil(int switch_ms) {
  std::vector<CommandRow> c;
  Add(&c, 1000, switch_ms, "planner_a");
  Add(&c, switch_ms, 8000, "planner_b");
  SwitchSpec spec;
  spec.fault_s = 5.0;
  spec.primary_returns = false;
  return AnalyseSwitch(c, spec);
}

TEST(AnalyseSwitchTest, AKilledPrimaryHandsOverAtTheDeadline) {
  // Given the primary owning until 52 ms after it was killed at 5 s, the standby after
  const SwitchResult r = KilledPrimaryFlownUntil(5052);
  // Then the switch took 52 ms, and the dead primary's samples inside the grace are the
  // switch itself, none from a failed planner
  EXPECT_NEAR(r.latency_ms, 52.0, 1e-6);
  EXPECT_EQ(r.non_owner_samples, 11);  // 5.000 ... 5.050
  EXPECT_EQ(r.from_failed_planner, 0);
  EXPECT_EQ(r.owner_changes, 1);
  EXPECT_FALSE(r.before_primary);
}

TEST(AnalyseSwitchTest, APlanOfAFailedPlannerFlownPastTheGraceIsCounted) {
  const SwitchResult r = KilledPrimaryFlownUntil(5300);  // flown 300 ms past the fault
  EXPECT_NEAR(r.latency_ms, 300.0, 1e-6);
  EXPECT_EQ(r.from_failed_planner, 40);  // 5.105 ... 5.295
}

TEST(AnalyseSwitchTest, NoSwitchIsReportedAsNone) {
  std::vector<CommandRow> c;
  Add(&c, 1000, 5000, "planner_a");
  Add(&c, 5000, 8000, "", /*mode=*/0);  // hover fallback, the standby never flew
  SwitchSpec spec;
  spec.fault_s = 5.0;
  const SwitchResult r = AnalyseSwitch(c, spec);
  EXPECT_TRUE(std::isnan(r.latency_ms));
  EXPECT_FALSE(r.before_primary);
}

TEST(AnalyseSwitchTest, AFaultBeforeThePrimarysFirstPlanIsNotASwitch) {
  std::vector<CommandRow> c;
  Add(&c, 1000, 8000, "planner_b");
  SwitchSpec spec;
  spec.fault_s = 0.5;
  const SwitchResult r = AnalyseSwitch(c, spec);
  EXPECT_TRUE(r.before_primary);
  EXPECT_TRUE(std::isnan(r.latency_ms));
}

TEST(AnalyseSwitchTest, AHungPrimaryTakesThePlanBackOnceAfterRecovery) {
  // Given a hang at 5 s, the standby from 5.05 s, the primary back at 6.1 s
  std::vector<CommandRow> c;
  Add(&c, 1000, 5050, "planner_a");
  Add(&c, 5050, 6100, "planner_b");
  Add(&c, 6100, 8000, "planner_a");
  SwitchSpec spec;
  spec.fault_s = 5.0;
  spec.recover_s = 6.0;
  const SwitchResult r = AnalyseSwitch(c, spec);
  EXPECT_NEAR(r.latency_ms, 50.0, 1e-6);
  EXPECT_TRUE(r.primary_back);
  EXPECT_EQ(r.owner_changes, 2);
  EXPECT_EQ(r.owner_changes_after_recovery, 1);
  // the same changes as OwnerChanges finds
  EXPECT_EQ(r.owner_changes, static_cast<int>(OwnerChanges(c).size()));
  EXPECT_EQ(r.owner_changes_after_recovery, static_cast<int>(OwnerChanges(c, spec.recover_s).size()));
  EXPECT_EQ(r.from_failed_planner, 0);
  // And a standby sample after the primary is back counts as a spurious one
  Add(&c, 8000, 8010, "planner_b");
  EXPECT_EQ(AnalyseSwitch(c, spec).non_owner_samples - r.non_owner_samples, 2);
}

TEST(AnalyseSwitchTest, BothPlannersKilledSwitchesToTheHoverFallback) {
  std::vector<CommandRow> c;
  Add(&c, 1000, 5050, "planner_a");
  Add(&c, 5050, 6000, "planner_b");
  Add(&c, 6000, 6260, "planner_b");     // its last plan, flown until the trajectory timeout
  Add(&c, 6260, 8000, "", /*mode=*/0);  // hover
  SwitchSpec spec;
  spec.fault_s = 5.0;
  spec.both_fail_s = 6.0;
  spec.primary_returns = false;
  const SwitchResult r = AnalyseSwitch(c, spec);
  EXPECT_NEAR(r.latency_ms, 260.0, 1e-6);
  EXPECT_EQ(r.from_failed_planner, 0);
}

TEST(OwnerChangesTest, CountsEachNewOwnerAcrossHoverCommands) {
  // Given planner_a, a hover gap, planner_a again, then planner_b, then planner_a
  std::vector<CommandRow> c;
  Add(&c, 1000, 2000, "planner_a");
  Add(&c, 2000, 2500, "", /*mode=*/0);
  Add(&c, 2500, 3000, "planner_a");
  Add(&c, 3000, 4000, "planner_b");
  Add(&c, 4000, 5000, "planner_a");
  // Then the hover gap is no change, the two hand-overs are
  const std::vector<OwnerChange> all = OwnerChanges(c);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_DOUBLE_EQ(all[0].t_s, 3.0);
  EXPECT_EQ(all[0].from, "planner_a");
  EXPECT_EQ(all[0].to, "planner_b");
  EXPECT_DOUBLE_EQ(all[1].t_s, 4.0);
  EXPECT_EQ(all[1].to, "planner_a");
  // And since a time: the owner before it is the previous one, a change at it counts
  EXPECT_EQ(OwnerChanges(c, 3.5).size(), 1u);
  EXPECT_EQ(OwnerChanges(c, 4.0).size(), 1u);
  EXPECT_TRUE(OwnerChanges(c, 4.001).empty());
  EXPECT_TRUE(OwnerChanges({}).empty());
}

TEST(OwnerSwitchesTest, TheGapRunsFromTheOldOwnersLastSampleToTheNewOwnersFirst) {
  // Given planner_a's plans every 10 ms until 5.000 s, then planner_b's from 5.052 s
  std::vector<TrajectoryRow> t;
  for (int ms = 1000; ms <= 5000; ms += 10) t.push_back({1e-3 * ms, 1e-3 * ms, "planner_a"});
  for (int ms = 5052; ms < 6000; ms += 10) t.push_back({1e-3 * ms, 1e-3 * ms, "planner_b"});
  t.push_back({6.0, 6.0, "planner_a"});
  const std::vector<OwnerSwitch> s = OwnerSwitches(t);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].from, "planner_a");
  EXPECT_EQ(s[0].to, "planner_b");
  EXPECT_DOUBLE_EQ(s[0].t_s, 5.052);
  EXPECT_NEAR(s[0].gap_ms, 52.0, 1e-9);
  EXPECT_EQ(s[1].to, "planner_a");
  EXPECT_NEAR(s[1].gap_ms, 8.0, 1e-9);  // planner_b's last at 5.992 s
  // And one owner throughout, or no trace, is no switch
  EXPECT_TRUE(OwnerSwitches({t.begin(), t.begin() + 10}).empty());
  EXPECT_TRUE(OwnerSwitches({}).empty());
}

TEST(ModeExitsTest, EachDepartureFromTheModeIsOneExit) {
  // Given hover, trajectory, a watchdog release, trajectory again, then hover
  std::vector<CommandRow> c;
  Add(&c, 0, 1000, "", /*mode=*/0);
  Add(&c, 1000, 3000, "planner_a");
  Add(&c, 3000, 3100, "", /*mode=*/2);
  Add(&c, 3100, 4000, "planner_a");
  Add(&c, 4000, 5000, "", /*mode=*/0);
  const std::vector<ModeExit> exits = ModeExits(c, /*mode=*/1);
  // Then the start in hover is no exit; the release and the final hover are
  ASSERT_EQ(exits.size(), 2u);
  EXPECT_DOUBLE_EQ(exits[0].t_s, 3.0);
  EXPECT_EQ(exits[0].to, 2);
  EXPECT_DOUBLE_EQ(exits[1].t_s, 4.0);
  EXPECT_EQ(exits[1].to, 0);
  // And hover was left once (for the trajectory at 1 s, and at 4 s never again)
  EXPECT_EQ(ModeExits(c, 0).size(), 1u);
  EXPECT_TRUE(ModeExits({c.begin() + 200, c.begin() + 300}, 1).empty());
}

TEST(OwnerSwitchesTest, ReadsTheTrajectoryTraceAndSkipsWhatItCannotRead) {
  const std::string path = testing::TempDir() + "/trajectory.csv";
  {
    std::ofstream f(path);
    f << "t_rx_s,t_start_s,source,seq,solve_time_s,cost,max_violation,iterations,horizon_s,kind\n"
      << "1.000,0.990,planner_a,1,0.004,1.5,1e-9,3,3.0,0\n"
      << "garbage\n"
      << "1.010,1.000,,2,0.004,1.5,1e-9,3,3.0,0\n"  // no source: not a trajectory
      << "1.060,1.050,planner_b,1,0.004,1.5,1e-9,3,3.0,0\n";
  }
  const std::vector<TrajectoryRow> t = ReadTrajectories(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t[0].t_start_s, 0.99);
  EXPECT_EQ(t[1].source, "planner_b");
  ASSERT_EQ(OwnerSwitches(t).size(), 1u);
  EXPECT_NEAR(OwnerSwitches(t)[0].gap_ms, 60.0, 1e-9);
  EXPECT_TRUE(ReadTrajectories(testing::TempDir() + "/none.csv").empty());
  std::remove(path.c_str());
}

TEST(TruthTest, ExcursionIsMeasuredFromWhereTheVehicleWasAtTheStart) {
  std::vector<TruthRow> t;
  t.push_back(Row(0.0, 1.0, 0.0, kPi / 2));
  t.push_back(Row(1.0, 1.0, 0.0, kPi / 2));
  t.push_back(Row(2.0, 1.08, -0.03, kPi / 2 + 0.1, Guard::kHold));
  t.push_back(Row(3.0, 0.96, 0.02, kPi / 2 - 0.05, Guard::kHold));
  t.push_back(Row(4.0, 1.0, 0.0, kPi / 2, Guard::kCommand));
  t.push_back(Row(5.0, 9.0, 0.0, kPi / 2, Guard::kCommand));  // outside the window
  const Excursion e = ExcursionBetween(t, 1.0, 4.0);
  EXPECT_DOUBLE_EQ(e.x0_m, 1.0);
  EXPECT_NEAR(e.max_dx_m, 0.08, 1e-12);
  EXPECT_NEAR(e.max_dz_m, 0.03, 1e-12);
  EXPECT_NEAR(e.max_pitch_deg, 0.1 * 180 / kPi, 1e-9);
  EXPECT_EQ(e.samples, 4);
  EXPECT_DOUBLE_EQ(CommandedAgainAfter(t, 1.5), 4.0);
  EXPECT_TRUE(std::isnan(CommandedAgainAfter(t, 5.5)));
  const std::array<double, 4> under = TimeUnderGuard(t, 0.0, 5.0);
  EXPECT_DOUBLE_EQ(under[static_cast<int>(Guard::kHold)], 2.0);
  EXPECT_DOUBLE_EQ(under[static_cast<int>(Guard::kCommand)], 3.0);
}

TEST(TruthTest, TheHoverCheckWrapsThePitch) {
  // Given a vehicle that looped once and hovers upright again (theta = 2 pi + pi/2)
  std::vector<TruthRow> t;
  for (int k = 0; k < 10; ++k) t.push_back(Row(10.0 + k, 0.01, 0.0, 2 * kPi + kPi / 2 + 0.001));
  const HoverVerdict v = HoverCheck(t, 10.0, 0.0, 0.05, 1.0);
  EXPECT_TRUE(v.pass) << v.max_theta_error_deg;
  EXPECT_NEAR(v.max_theta_error_deg, 0.001 * 180 / kPi, 1e-9);
  // and fails on an x error, and on no samples at all
  EXPECT_FALSE(HoverCheck(t, 10.0, 0.1, 0.05, 1.0).pass);
  EXPECT_FALSE(HoverCheck(t, 30.0, 0.0, 0.05, 1.0).pass);
}

TEST(TruthTest, TheLiveHoverJudgeCountsADivergedStateAsTheWorstError) {
  HoverJudge judge(0.05, 1.0);
  EXPECT_FALSE(judge.verdict().pass);  // no sample: no pass
  judge.Add(0.01, kPi / 2 - 0.01, 0.0);
  EXPECT_TRUE(judge.verdict().pass);
  EXPECT_NEAR(judge.verdict().max_theta_error_deg, 0.01 * 180 / kPi, 1e-9);
  judge.Add(0.0, kPi / 2 + kPi, 0.0);  // upside down: 180 deg, the most a wrap allows
  EXPECT_NEAR(judge.verdict().max_theta_error_deg, 180.0, 1e-9);
  HoverJudge diverged(0.05, 1.0);
  diverged.Add(0.0, kPi / 2, 0.0);
  diverged.Add(std::nan(""), kPi / 2, 0.0);
  EXPECT_FALSE(diverged.verdict().pass);
  EXPECT_TRUE(std::isinf(diverged.verdict().max_x_error_m));
  EXPECT_EQ(diverged.verdict().samples, 2);
}

TEST(TruthTest, ReadsTheLaunchersTracesAndSkipsWhatItCannotRead) {
  const std::string path = testing::TempDir() + "/truth.csv";
  {
    std::ofstream f(path);
    f << "t_s,x_m,z_m,theta_rad,x_dot_m_s,z_dot_m_s,theta_dot_rad_s,f_xb_n,f_zb_n,armed,"
         "safe_command,mode,trajectory_source,guard\n"
      << "0.1,-6,0,1.57,0,0,0,4,0,0,0,-1,,0\n"         // not armed yet
      << "0.2,-6,0,1.57,0,0,0,4,0,1,0,1,planner_a,1\n"
      << "garbage\n"
      << "0.3,-5.9,0,1.57,0.1,0,0,4,0,1,0,1,planner_a,2\n";
  }
  const std::vector<TruthRow> t = ReadTruth(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_DOUBLE_EQ(LiveTime(t), 0.2);
  EXPECT_EQ(t[0].guard, Guard::kCommand);
  EXPECT_EQ(t[1].guard, Guard::kHold);
  EXPECT_DOUBLE_EQ(t[1].q[3], 0.1);
  EXPECT_TRUE(ReadTruth(testing::TempDir() + "/none.csv").empty());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace harrier::analysis
