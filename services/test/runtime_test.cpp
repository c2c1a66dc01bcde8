#include <cstdlib>

#include <gtest/gtest.h>

#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/runtime.hpp"

namespace harrier::services {
namespace {

TEST(RuntimeTest, DomainIdFromCliEnvOrDefault) {
  unsetenv("HARRIER_DOMAIN_ID");
  EXPECT_EQ(ResolveDomainId(-1), 0);
  EXPECT_EQ(ResolveDomainId(7), 7);
  setenv("HARRIER_DOMAIN_ID", "42", 1);
  EXPECT_EQ(ResolveDomainId(-1), 42);
  EXPECT_EQ(ResolveDomainId(3), 3);  // the command line wins
  setenv("HARRIER_DOMAIN_ID", "300", 1);
  EXPECT_THROW(ResolveDomainId(-1), std::invalid_argument);
  setenv("HARRIER_DOMAIN_ID", "abc", 1);
  EXPECT_THROW(ResolveDomainId(-1), std::invalid_argument);
  unsetenv("HARRIER_DOMAIN_ID");
  EXPECT_THROW(ResolveDomainId(233), std::invalid_argument);
}

TEST(RuntimeTest, ThrottleLetsOnePerPeriodAndCountsTheRest) {
  LogThrottle throttle(1.0);
  uint64_t suppressed = 99;
  EXPECT_TRUE(throttle.Allow(0, &suppressed));
  EXPECT_EQ(suppressed, 0u);
  EXPECT_FALSE(throttle.Allow(500'000'000));
  EXPECT_FALSE(throttle.Allow(900'000'000));
  EXPECT_TRUE(throttle.Allow(1'000'000'000, &suppressed));
  EXPECT_EQ(suppressed, 2u);
}

TEST(RuntimeTest, PercentilesAreNearestRank) {
  SampleStats stats;
  for (int i = 1; i <= 100; ++i) stats.Add(i);
  EXPECT_EQ(stats.Percentile(50), 50);
  EXPECT_EQ(stats.Percentile(99), 99);
  EXPECT_EQ(stats.Percentile(100), 100);
  EXPECT_EQ(stats.Max(), 100);
  EXPECT_DOUBLE_EQ(stats.Mean(), 50.5);
  SampleStats ring(10);
  for (int i = 0; i < 25; ++i) ring.Add(i);
  EXPECT_EQ(ring.count(), 25u);
  EXPECT_EQ(ring.Percentile(0), 15);  // only the newest 10 are kept
  EXPECT_EQ(ring.kept(), 10u);
  // the largest of all, though, even once it has left the ring
  SampleStats peak(4);
  for (double v : {1.0, 90.0, 2.0, 3.0, 4.0, 5.0, 6.0}) peak.Add(v);
  EXPECT_EQ(peak.Percentile(100), 6);
  EXPECT_EQ(peak.Max(), 90);
}

}  // namespace
}  // namespace harrier::services
