#include "clock_probe.hpp"

#include <gtest/gtest.h>

namespace harrier::launch {
namespace {

// A host whose clock is `offset_ns` ahead; the ping takes `up_ns`, the pong `down_ns`,
// the host answers `hold_ns` after receiving.
RoundTrip Trip(int64_t t1, int64_t offset_ns, int64_t up_ns, int64_t hold_ns, int64_t down_ns) {
  RoundTrip r;
  r.t1_ns = t1;
  r.t2_ns = t1 + up_ns + offset_ns;
  r.t3_ns = r.t2_ns + hold_ns;
  r.t4_ns = t1 + up_ns + hold_ns + down_ns;
  return r;
}

TEST(ClockProbeTest, SymmetricTripGivesTheOffsetAndExcludesTheHostsHold) {
  const RoundTrip r = Trip(1'000'000'000, 5'000'000, 200'000, 3'000'000, 200'000);
  EXPECT_NEAR(r.OffsetMs(), 5.0, 1e-9);
  EXPECT_NEAR(r.RoundTripMs(), 0.4, 1e-9);
}

TEST(ClockProbeTest, EstimateTakesTheShortestRoundTripAndIsWithinHalfOfIt) {
  // Asymmetric, queued trips bias the offset by half their asymmetry; the shortest one
  // (0.3 ms, nearly symmetric) wins.
  const std::vector<RoundTrip> trips = {Trip(0, -2'000'000, 9'000'000, 0, 100'000),
                                        Trip(1, -2'000'000, 150'000, 50'000, 150'000),
                                        Trip(2, -2'000'000, 100'000, 0, 7'000'000)};
  const OffsetEstimate e = EstimateOffset(trips);
  EXPECT_EQ(e.samples, 3);
  EXPECT_NEAR(e.round_trip_ms, 0.3, 1e-9);
  EXPECT_NEAR(e.offset_ms, -2.0, 0.5 * e.round_trip_ms);
  EXPECT_GT(std::abs(trips[0].OffsetMs() + 2.0), 4.0);  // the long trip alone would be far off
}

TEST(ClockProbeTest, NoTripsNoEstimate) { EXPECT_EQ(EstimateOffset({}).samples, 0); }

}  // namespace
}  // namespace harrier::launch
