#include "harrier/model/steady_flight.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "harrier/model/angle.hpp"

namespace harrier::model {
namespace {


TEST(SteadyFlightTest, ZeroVelocityIsHover) {
  const DuctedFanParams p;
  const SteadyFlight s = SolveSteadyFlight(p, 0.0);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_NEAR(s.theta_rad, kPi / 2, 1e-9);
  EXPECT_NEAR(s.input(kU0), p.mg_eff_n, 1e-9);
  EXPECT_NEAR(s.input(kU1), 0.0, 1e-9);
}

TEST(SteadyFlightTest, EveryVelocityOfTheEnvelopeHoldsLevelFlight) {
  // Given the fan's model and forward velocities across the forward flight envelope
  const DuctedFanParams p;
  const DuctedFan fan(p);
  for (double v = -6.0; v <= 6.0; v += 0.5) {
    // When solving for steady level flight
    const SteadyFlight s = SolveSteadyFlight(p, v);
    ASSERT_TRUE(s.ok) << "v = " << v << ": " << s.message;
    // Then eq. (20) gives zero accelerations there
    const StateVector q = s.State(1.0, -0.5, v);
    EXPECT_LT(fan.Derivative(q, s.input).tail<3>().cwiseAbs().maxCoeff(), 1e-9) << "v = " << v;
    // and the fan pitches into the direction of flight: forward tilts theta below pi/2
    if (v > 0.1) EXPECT_LT(s.theta_rad, kPi / 2) << "v = " << v;
    if (v < -0.1) EXPECT_GT(s.theta_rad, kPi / 2) << "v = " << v;
  }
}

TEST(SteadyFlightTest, NonFiniteVelocityIsRefused) {
  const SteadyFlight s = SolveSteadyFlight(DuctedFanParams{}, NAN);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("not finite"), std::string::npos);
}

TEST(SteadyFlightTest, BalanceInputZeroesTheTranslationalAccelerations) {
  const DuctedFanParams p;
  const DuctedFan fan(p);
  for (double theta : {0.0, 0.4, kPi / 2, 2.5}) {
    StateVector q = StateVector::Zero();
    q(kTheta) = theta;
    q(kXDot) = 3.0;
    q(kZDot) = -0.4;
    const InputVector u = TranslationalBalanceInput(p, q);
    const StateVector dq = fan.Derivative(q, u);
    EXPECT_NEAR(dq(kXDot), 0.0, 1e-12) << theta;
    EXPECT_NEAR(dq(kZDot), 0.0, 1e-12) << theta;
  }
}

}  // namespace
}  // namespace harrier::model
