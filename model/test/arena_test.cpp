#include "harrier/model/arena.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace harrier::model {
namespace {

TEST(ArenaTest, TargetsInsideIncludingTheEdgesAreAccepted) {
  const Arena a;
  EXPECT_EQ(a.Validate(), "");
  EXPECT_EQ(a.CheckTarget(0.0, 0.0), "");
  EXPECT_EQ(a.CheckTarget(-6.0, -0.3), "");
  EXPECT_EQ(a.CheckTarget(a.x_max_m, a.z_min_m), "");
  EXPECT_EQ(a.CheckAltitude(a.z_max_m), "");
}

TEST(ArenaTest, FatFingeredAndNonFiniteTargetsAreRefusedWithTheExtent) {
  const Arena a;
  const std::string far = a.CheckTarget(1e9, 0.0);
  EXPECT_NE(far.find("target (1e+09, 0) m: outside the arena's x in [-20, 20] m"), std::string::npos) << far;
  EXPECT_NE(a.CheckTarget(0.0, 22.0), "");   // 2.2 typed as 22: below the stand's end
  EXPECT_NE(a.CheckTarget(0.0, -0.95), "");  // above the travel less its margin
  EXPECT_NE(a.CheckTarget(std::numeric_limits<double>::quiet_NaN(), 0.0), "");
  EXPECT_NE(a.CheckTarget(0.0, std::numeric_limits<double>::infinity()), "");
  const std::string high = a.CheckAltitude(1e9);
  EXPECT_NE(high.find("altitude z = 1e+09 m: outside"), std::string::npos) << high;
  EXPECT_NE(a.CheckAltitude(std::numeric_limits<double>::quiet_NaN()), "");
}

TEST(ArenaTest, AnEmptyOrNonFiniteExtentIsInvalid) {
  Arena a;
  a.x_max_m = a.x_min_m;
  EXPECT_NE(a.Validate().find("x_max_m"), std::string::npos);
  a = Arena{};
  a.z_min_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(a.Validate().find("z_max_m"), std::string::npos);
}

}  // namespace
}  // namespace harrier::model
