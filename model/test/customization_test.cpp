#include "harrier/model/customization.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace harrier::model {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The reason Validate() gives with the vehicle at the origin; it must name `field`.
void ExpectRefused(const Customization& c, const std::string& field, const std::string& rule) {
  const std::string e = Validate(c, 0.0, 0.0);
  EXPECT_NE(e.find(field), std::string::npos) << "reason: '" << e << "'";
  EXPECT_NE(e.find(rule), std::string::npos) << "reason: '" << e << "'";
}

TEST(CustomizationTest, NothingCustomizedIsValid) { EXPECT_EQ(Validate(Customization{}, 0, 0), ""); }

TEST(CustomizationTest, AFullValidChangeIsAccepted) {
  Customization c;
  c.version = 3;
  c.q_diag = (Eigen::Matrix<double, 6, 1>() << 0.4, 15, 4, 1, 3, 0.3).finished();
  c.r_diag = Eigen::Vector2d(0.5, 0.5);
  c.clf_gamma = 0.075;
  c.horizon_s = 1.5;
  c.mass_kg = 2.53;
  c.inertia_kg_m2 = 0.06;
  c.mg_eff_n = 4.6;
  c.fxb_bounds = InputBounds{0.0, 4.0};
  c.fzb_bounds = InputBounds{-2.0, 2.0};
  c.z_floor_m = 0.7;
  c.z_ceiling_m = -0.7;
  c.circles = {{-3.0, 0.0, 0.5}};
  c.boxes = {{-2.0, -1.0, -0.5, 0.5}};
  EXPECT_EQ(Validate(c, 0.0, 0.0), "");
}

TEST(CustomizationTest, BadWeightsAreRefused) {
  Customization c;
  c.q_diag = Eigen::Matrix<double, 6, 1>::Ones();
  (*c.q_diag)(2) = -1.0;
  ExpectRefused(c, "q_diag[2] = -1", "finite");
  (*c.q_diag)(2) = kNan;
  ExpectRefused(c, "q_diag[2]", "finite");
  c = {};
  c.r_diag = Eigen::Vector2d(0.5, 0.0);
  ExpectRefused(c, "r_diag[1] = 0", "(0, 1e6]");
  c = {};
  c.clf_gamma = kInf;
  ExpectRefused(c, "clf_gamma", "finite");
  c = {};
  c.horizon_s = 0.1;
  ExpectRefused(c, "horizon_s = 0.1", "[0.2, 30]");
}

TEST(CustomizationTest, ModelParametersOutOfTheirPhysicalRangeAreRefused) {
  Customization c;
  c.mass_kg = -2.2;
  ExpectRefused(c, "mass_kg = -2.2", "[0.1, 100] kg");
  c = {};
  c.inertia_kg_m2 = 0.0;
  ExpectRefused(c, "inertia_kg_m2 = 0", "kg m^2");
  c = {};
  c.mg_eff_n = kNan;
  ExpectRefused(c, "mg_eff_n", "[0.01, 1000] N");
}

TEST(CustomizationTest, ALowerBoundAboveItsUpperBoundIsRefused) {
  Customization c;
  c.fxb_bounds = InputBounds{9.0, 4.0};
  ExpectRefused(c, "fxb_bounds.min_n = 9", "must be below max_n = 4");
  c = {};
  c.fzb_bounds = InputBounds{-1.0, 1000.0};
  ExpectRefused(c, "fzb_bounds.max_n = 1000", "+-100 N");
}

TEST(CustomizationTest, AKeepOutRegionContainingTheVehicleIsRefused) {
  Customization c;
  c.circles = {{5.0, 0.0, 1.0}, {0.1, 0.0, 0.2}};
  ExpectRefused(c, "circles[1]", "contains the vehicle (x 0.000, z 0.000) m");
  c = {};
  c.boxes = {{-0.5, 0.5, -0.1, 0.1}};
  ExpectRefused(c, "boxes[0]", "contains the vehicle");
  // The same regions elsewhere are fine
  EXPECT_EQ(Validate(c, 2.0, 0.0), "");
}

TEST(CustomizationTest, BadRegionsAreRefused) {
  Customization c;
  c.circles = {{1.0, 0.0, -0.5}};
  ExpectRefused(c, "circles[0].radius_m = -0.5", "> 0");
  c = {};
  c.boxes = {{2.0, 1.0, 0.0, 1.0}};
  ExpectRefused(c, "boxes[0].x_min_m = 2", "below x_max_m = 1");
  c = {};
  c.circles.assign(17, KeepOutCircle{5.0, 0.0, 0.1});
  ExpectRefused(c, "circles = 17", "at most 16");
  c = {};
  c.z_floor_m = -0.5;
  c.z_ceiling_m = 0.5;
  ExpectRefused(c, "z_ceiling_m = 0.5", "smaller than z_floor_m");
  c = {};
  c.z_floor_m = -0.1;  // the vehicle at z = 0 is below a floor at -0.1 (z down)
  ExpectRefused(c, "z_floor_m = -0.1", "is below it");
}

TEST(CustomizationTest, ConditionOverridesTheModel) {
  Customization c;
  c.mass_kg = 2.53;
  const DuctedFanParams p = Customized(DuctedFanParams{}, c);
  EXPECT_EQ(p.mass_kg, 2.53);
  EXPECT_EQ(p.mg_eff_n, DuctedFanParams{}.mg_eff_n);
}

TEST(CustomizationTest, ClearanceIsTheDistanceToTheNearestRegion) {
  Customization c;
  EXPECT_EQ(RegionClearance(c, 0, 0), kInf);
  c.circles = {{3.0, 0.0, 1.0}};
  c.boxes = {{-2.0, -1.0, -0.5, 0.5}};
  c.z_floor_m = 0.8;
  EXPECT_NEAR(RegionClearance(c, 0.0, 0.0), 0.8, 1e-12);     // the floor
  EXPECT_NEAR(RegionClearance(c, 1.5, -0.5), std::hypot(1.5, 0.5) - 1.0, 1e-12);
  EXPECT_NEAR(RegionClearance(c, -1.5, 0.0), -0.5, 1e-12);   // 0.5 m deep in the box
  EXPECT_NEAR(RegionClearance(c, -0.5, -1.0), std::hypot(0.5, 0.5), 1e-12);  // a corner
}

TEST(CustomizationTest, SameConditionComparesOnlyTheModelAndTheBounds) {
  Customization a, b;
  a.horizon_s = 2.0;  // mission and environment do not matter
  b.circles.push_back({1.0, 0.0, 0.2});
  EXPECT_TRUE(SameCondition(a, b));
  b.fxb_bounds = InputBounds{0.0, 4.0};
  EXPECT_FALSE(SameCondition(a, b));
  a.fxb_bounds = InputBounds{0.0, 4.0};
  EXPECT_TRUE(SameCondition(a, b));
  a.mass_kg = 2.53;
  EXPECT_FALSE(SameCondition(a, b));
}

Customization Version(uint32_t v, double mass_kg) {
  Customization c;
  c.version = v;
  c.mass_kg = mass_kg;
  return c;
}

TEST(CustomizationVersionTest, VersionsOnlyIncreaseAndMeanOneContent) {
  std::string reason;
  const Customization five = Version(5, 2.2);
  EXPECT_EQ(CheckVersion(nullptr, Version(1, 2.2), &reason), VersionVerdict::kNew);
  EXPECT_EQ(CheckVersion(nullptr, Version(0, 2.2), &reason), VersionVerdict::kRefused);
  EXPECT_NE(reason.find("version 0"), std::string::npos) << reason;
  EXPECT_EQ(CheckVersion(&five, Version(6, 2.3), &reason), VersionVerdict::kNew);
  EXPECT_EQ(CheckVersion(&five, Version(5, 2.2), &reason), VersionVerdict::kRepeat);
  EXPECT_EQ(CheckVersion(&five, Version(5, 2.4), &reason), VersionVerdict::kRefused);
  EXPECT_NE(reason.find("version 5 is in force with other content"), std::string::npos) << reason;
  EXPECT_EQ(CheckVersion(&five, Version(3, 2.2), &reason), VersionVerdict::kRefused);
  EXPECT_NE(reason.find("below 5"), std::string::npos) << reason;
  Customization circle = five;
  circle.circles.push_back({1, 0, 0.2});
  EXPECT_FALSE(SameContent(five, circle));
  EXPECT_EQ(CheckVersion(&five, circle, &reason), VersionVerdict::kRefused);
}

constexpr int64_t kS = 1'000'000'000;

TEST(VersionFollowerTest, AdoptsWhatTheStrongestPublishingPlannerHasInForce) {
  VersionFollower f(1.0);
  f.OnVersion(Version(1, 2.2));
  f.OnVersion(Version(2, 50.0));  // a version the planners refuse: never reported
  EXPECT_FALSE(f.Due(10 * kS));   // no planner yet: nothing
  f.OnReport({"planner_b", 10, true, 1, 10 * kS});
  f.OnReport({"planner_a", 20, true, 0, 10 * kS});  // the owner, nothing in force yet
  EXPECT_FALSE(f.Due(10 * kS));
  f.OnReport({"planner_a", 20, true, 1, 10 * kS + 1});
  ASSERT_TRUE(f.Due(10 * kS + 1));
  EXPECT_EQ(f.Due(10 * kS + 1)->version, 1u);
  f.Settled(1);
  EXPECT_FALSE(f.Due(10 * kS + 2));  // settled: tried once
  // The owner dies (no status for over 1 s): the standby's word counts.
  f.OnVersion(Version(3, 2.3));
  f.OnReport({"planner_b", 10, true, 3, 12 * kS});
  ASSERT_TRUE(f.Due(12 * kS));
  EXPECT_EQ(f.Due(12 * kS)->version, 3u);
  // A version whose content was never received cannot be adopted.
  f.OnReport({"planner_b", 10, true, 4, 12 * kS + 1});
  EXPECT_FALSE(f.Due(12 * kS + 1));
  // A planner that does not publish (warming up) is not the owner.
  VersionFollower g(1.0);
  g.OnVersion(Version(7, 2.2));
  g.OnReport({"planner_a", 20, false, 7, kS});
  EXPECT_FALSE(g.Due(kS));
}

// Two consoles that sent version 1 at once: the planners hold different contents under one
// number. The follower takes the owner's.
TEST(VersionFollowerTest, TakesTheOwnersContentOfANumber) {
  VersionFollower f(1.0);
  f.OnVersion(Version(1, 2.1), "planner_b");
  f.OnVersion(Version(1, 2.5), "planner_a");
  f.OnReport({"planner_b", 10, true, 1, kS});
  f.OnReport({"planner_a", 20, true, 1, kS});
  ASSERT_TRUE(f.Due(kS));
  EXPECT_EQ(*f.Due(kS)->mass_kg, 2.5);
}

TEST(VersionFollowerTest, HoldsTheNewestVersionsOnly) {
  VersionFollower f(1.0);
  for (uint32_t v = 1; v <= VersionFollower::kHeld + 2; ++v) f.OnVersion(Version(v, 2.2));
  f.OnReport({"planner_a", 20, true, 1, kS});
  EXPECT_FALSE(f.Due(kS));  // dropped: the oldest of more than kHeld
  f.OnReport({"planner_a", 20, true, VersionFollower::kHeld + 2, kS});
  EXPECT_TRUE(f.Due(kS));
}

}  // namespace
}  // namespace harrier::model
