#include "restart_schedule.hpp"

#include <gtest/gtest.h>

namespace harrier::launch {
namespace {

RestartPolicySpec OnFailure(double backoff_s, double max_backoff_s, uint32_t max_restarts) {
  return RestartPolicySpec{true, backoff_s, max_backoff_s, max_restarts};
}

TEST(RestartScheduleTest, TheDelayDoublesUpToItsMaximum) {
  RestartSchedule s(OnFailure(1.0, 8.0, 10));
  for (double expected : {1.0, 2.0, 4.0, 8.0, 8.0, 8.0}) {
    const RestartSchedule::Decision d = s.OnFailure();
    ASSERT_TRUE(d.delay_s);
    EXPECT_DOUBLE_EQ(*d.delay_s, expected);
    s.OnRestarted();
  }
  EXPECT_EQ(s.restarts(), 6);
  EXPECT_FALSE(s.given_up());
}

TEST(RestartScheduleTest, GivesUpAfterItsRestartsAreUsed) {
  RestartSchedule s(OnFailure(0.5, 30.0, 2));
  ASSERT_TRUE(s.OnFailure().delay_s);
  s.OnRestarted();
  ASSERT_TRUE(s.OnFailure().delay_s);
  s.OnRestarted();
  const RestartSchedule::Decision d = s.OnFailure();
  EXPECT_FALSE(d.delay_s);
  EXPECT_EQ(d.why_not, "2 restarts used");
  EXPECT_TRUE(s.given_up());
}

TEST(RestartScheduleTest, NeverRestartsUnderPolicyNever) {
  RestartSchedule s(RestartPolicySpec{});
  const RestartSchedule::Decision d = s.OnFailure();
  EXPECT_FALSE(d.delay_s);
  EXPECT_EQ(d.why_not, "restart policy never");
  EXPECT_TRUE(s.given_up());
}

TEST(RestartScheduleTest, AFirstDelayAboveTheMaximumIsCapped) {
  RestartSchedule s(OnFailure(10.0, 4.0, 5));
  const RestartSchedule::Decision d = s.OnFailure();
  ASSERT_TRUE(d.delay_s);
  EXPECT_DOUBLE_EQ(*d.delay_s, 4.0);
}

TEST(RestartScheduleTest, ZeroBackoffRestartsAtOnceEveryTime) {
  RestartSchedule s(OnFailure(0.0, 30.0, 3));
  for (int i = 0; i < 3; ++i) {
    const RestartSchedule::Decision d = s.OnFailure();
    ASSERT_TRUE(d.delay_s);
    EXPECT_DOUBLE_EQ(*d.delay_s, 0.0);
    s.OnRestarted();
  }
  EXPECT_FALSE(s.OnFailure().delay_s);
}

}  // namespace
}  // namespace harrier::launch
