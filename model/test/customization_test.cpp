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

}  // namespace
}  // namespace harrier::model
