#include "harrier/estimator/model_customizer.hpp"

#include <gtest/gtest.h>

namespace harrier::estimator {
namespace {

constexpr int64_t kMs = 1'000'000;

model::Customization Weight(uint32_t version, double mg_eff_n) {
  model::Customization c;
  c.version = version;
  c.mg_eff_n = mg_eff_n;
  return c;
}

// An absurd weight the planners refuse is never the filter's model: the estimator waits for
// the owning planner to report a version in force.
TEST(ModelCustomizerTest, TheFilterTakesOnlyWhatTheOwningPlannerPutInForce) {
  const model::DuctedFan fan;
  Ekf ekf(fan, EkfConfig{});
  ModelCustomizer customizer(fan.params(), /*from_planners=*/true);
  EXPECT_FALSE(customizer.OnCustomization(Weight(1, 1000.0), "", 0, 0, kMs, &ekf));
  EXPECT_FALSE(customizer.OnPlannerStatus({"planner_a", 20, true, 0, 2 * kMs}, &ekf));
  EXPECT_DOUBLE_EQ(ekf.model().params().mg_eff_n, fan.params().mg_eff_n);
  EXPECT_EQ(customizer.in_force(), 0u);

  customizer.OnCustomization(Weight(2, 4.4), "", 0, 0, 3 * kMs, &ekf);
  const auto change = customizer.OnPlannerStatus({"planner_a", 20, true, 2, 4 * kMs}, &ekf);
  ASSERT_TRUE(change);
  EXPECT_TRUE(change->applied);
  EXPECT_DOUBLE_EQ(ekf.model().params().mg_eff_n, 4.4);
  EXPECT_EQ(customizer.in_force(), 2u);
  // A status arriving before the content: taken when the content arrives.
  EXPECT_FALSE(customizer.OnPlannerStatus({"planner_a", 20, true, 3, 5 * kMs}, &ekf));
  const auto late = customizer.OnCustomization(Weight(3, 4.2), "", 0, 0, 6 * kMs, &ekf);
  ASSERT_TRUE(late);
  EXPECT_DOUBLE_EQ(ekf.model().params().mg_eff_n, 4.2);
}

TEST(ModelCustomizerTest, AloneItValidatesAndKeepsVersionsIncreasing) {
  const model::DuctedFan fan;
  Ekf ekf(fan, EkfConfig{});
  ModelCustomizer customizer(fan.params(), /*from_planners=*/false);
  const auto bad = customizer.OnCustomization(Weight(1, -4.0), "", 0, 0, kMs, &ekf);
  ASSERT_TRUE(bad);
  EXPECT_FALSE(bad->applied);
  const auto good = customizer.OnCustomization(Weight(4, 4.4), "", 0, 0, kMs, &ekf);
  ASSERT_TRUE(good);
  EXPECT_TRUE(good->applied) << good->reason;
  EXPECT_FALSE(customizer.OnCustomization(Weight(4, 4.4), "", 0, 0, kMs, &ekf));  // a repeat
  const auto lower = customizer.OnCustomization(Weight(3, 4.0), "", 0, 0, kMs, &ekf);
  ASSERT_TRUE(lower);
  EXPECT_FALSE(lower->applied);
  EXPECT_NE(lower->reason.find("below 4"), std::string::npos) << lower->reason;
  const auto garbled = customizer.OnCustomization(Weight(5, 4.0), "q_diag: 5 values", 0, 0, kMs, &ekf);
  ASSERT_TRUE(garbled);
  EXPECT_EQ(garbled->reason, "q_diag: 5 values");
  EXPECT_DOUBLE_EQ(ekf.model().params().mg_eff_n, 4.4);
}

}  // namespace
}  // namespace harrier::estimator
