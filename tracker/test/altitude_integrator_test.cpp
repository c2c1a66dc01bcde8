#include "harrier/tracker/altitude_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "harrier/model/angle.hpp"

namespace harrier::tracker {
namespace {

using model::InputVector;

using model::kPi;
const InputVector kMin(0.0, -4.0);
const InputVector kMax(12.0, 4.0);
const InputVector kFree(5.0, 0.0);  // a command inside the limits

AltitudeIntegratorConfig On(double ki = 2.0) {
  AltitudeIntegratorConfig c;
  c.ki_n_per_m_s = ki;
  return c;
}

TEST(AltitudeIntegratorTest, BelowTheCommandedAltitudeAddsThrust) {
  // Given the vehicle 5 cm below its commanded altitude (z down) at hover pitch
  AltitudeIntegrator i(On(2.0));
  // When 1 s of 10 ms steps is integrated
  for (int k = 0; k < 100; ++k) i.Update(0.05, 0.0, 0.01, kFree, kMin, kMax);
  // Then F_i = k_i * error * t and all of it goes to F_Xb at theta = pi/2
  EXPECT_NEAR(i.force_n(), 2.0 * 0.05 * 1.0, 1e-12);
  EXPECT_NEAR(i.FxbCorrection(kPi / 2), i.force_n(), 1e-12);
  // And only the vertical share at a 60 deg pitch, none when the thrust points down
  EXPECT_NEAR(i.FxbCorrection(kPi / 3), std::sin(kPi / 3) * i.force_n(), 1e-12);
  EXPECT_EQ(i.FxbCorrection(-kPi / 2), 0.0);
}

TEST(AltitudeIntegratorTest, AboveTheCommandedAltitudeTakesThrustAway) {
  AltitudeIntegrator i(On(2.0));
  for (int k = 0; k < 10; ++k) i.Update(-0.1, 0.0, 0.01, kFree, kMin, kMax);
  EXPECT_NEAR(i.force_n(), -2.0 * 0.1 * 0.1, 1e-12);
}

TEST(AltitudeIntegratorTest, HoldsOutsideTheBand) {
  // Given a 0.25 m band and an error of 0.3 m (a maneuver's transient)
  AltitudeIntegrator i(On(2.0));
  i.Update(0.1, 0.0, 0.01, kFree, kMin, kMax);
  const double before = i.force_n();
  i.Update(0.3, 0.0, 0.01, kFree, kMin, kMax);
  // Then F_i is held, not reset
  EXPECT_EQ(i.force_n(), before);
  EXPECT_GT(before, 0.0);
}

TEST(AltitudeIntegratorTest, DoesNotWindUpAtTheThrustLimit) {
  // Given F_Xb saturated at its upper limit and the vehicle below its altitude
  AltitudeIntegrator i(On(2.0));
  const InputVector at_max(12.0, 0.0);
  for (int k = 0; k < 1000; ++k) i.Update(0.2, 0.0, 0.01, at_max, kMin, kMax);
  // Then the integral does not grow, and each held step is counted
  EXPECT_EQ(i.force_n(), 0.0);
  EXPECT_EQ(i.held_at_limit(), 1000u);
  // But an error that asks for less thrust still integrates
  i.Update(-0.2, 0.0, 0.01, at_max, kMin, kMax);
  EXPECT_LT(i.force_n(), 0.0);
  // And at the lower limit an error that asks for even less thrust is held
  const InputVector at_min(0.0, 0.0);
  const double before = i.force_n();
  i.Update(-0.2, 0.0, 0.01, at_min, kMin, kMax);
  EXPECT_EQ(i.force_n(), before);
}

TEST(AltitudeIntegratorTest, ClampedToTheMaximumForce) {
  AltitudeIntegratorConfig c = On(100.0);
  c.max_force_n = 0.8;
  AltitudeIntegrator i(c);
  for (int k = 0; k < 1000; ++k) i.Update(0.2, 0.0, 0.01, kFree, kMin, kMax);
  EXPECT_EQ(i.force_n(), 0.8);
  for (int k = 0; k < 1000; ++k) i.Update(-0.2, 0.0, 0.01, kFree, kMin, kMax);
  EXPECT_EQ(i.force_n(), -0.8);
}

TEST(AltitudeIntegratorTest, ALongGapIntegratesAtMostMaxStep) {
  AltitudeIntegrator i(On(1.0));
  i.Update(0.1, 0.0, 10.0, kFree, kMin, kMax);  // 10 s without an estimate
  EXPECT_NEAR(i.force_n(), 1.0 * 0.1 * 0.05, 1e-12);
}

TEST(AltitudeIntegratorTest, ResetAndBadSamples) {
  AltitudeIntegrator i(On(2.0));
  i.Update(0.1, 0.0, 0.01, kFree, kMin, kMax);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double before = i.force_n();
  i.Update(nan, 0.0, 0.01, kFree, kMin, kMax);
  i.Update(0.1, nan, 0.01, kFree, kMin, kMax);
  i.Update(0.1, 0.0, nan, kFree, kMin, kMax);
  i.Update(0.1, 0.0, -0.01, kFree, kMin, kMax);
  EXPECT_EQ(i.force_n(), before);
  EXPECT_EQ(i.FxbCorrection(nan), 0.0);
  i.Reset();
  EXPECT_EQ(i.force_n(), 0.0);
}

TEST(AltitudeIntegratorTest, OffByDefault) {
  AltitudeIntegrator i(AltitudeIntegratorConfig{});
  EXPECT_FALSE(i.enabled());
  i.Update(0.1, 0.0, 0.01, kFree, kMin, kMax);
  EXPECT_EQ(i.force_n(), 0.0);
}

TEST(AltitudeIntegratorTest, BadConfigNamesTheField) {
  const auto refused = [](AltitudeIntegratorConfig c, const std::string& field) {
    try {
      AltitudeIntegrator i(c);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  AltitudeIntegratorConfig c;
  c.ki_n_per_m_s = -1.0;
  refused(c, "ki_n_per_m_s");
  c = {};
  c.band_m = 0.0;
  refused(c, "band_m");
  c = {};
  c.max_force_n = std::numeric_limits<double>::infinity();
  refused(c, "max_force_n");
  c = {};
  c.max_step_s = std::numeric_limits<double>::quiet_NaN();
  refused(c, "max_step_s");
}

}  // namespace
}  // namespace harrier::tracker
