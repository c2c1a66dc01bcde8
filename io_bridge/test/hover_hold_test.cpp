#include "harrier/io_bridge/hover_hold.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "harrier/io_bridge/simulator.hpp"
#include "harrier/model/angle.hpp"

namespace harrier::io_bridge {
namespace {

using model::kPi;
using model::StateVector;

// Flies the plant under a pitch PD law toward theta_d, the thrust holding altitude, for
// `seconds` or until x' reaches `until_speed`; the hold's estimator fuses the measurements
// at 200 Hz all along, with the input the plant is given, as in io_bridge.
void FlyPitch(Simulator* sim, HoverHold* hold, double theta_d, double seconds,
              double until_speed = 1e9) {
  const double dt = 0.001;
  const model::DuctedFanParams& p = sim->model().params();
  for (int k = 0; k < static_cast<int>(seconds / dt); ++k) {
    const StateVector& q = sim->truth();
    if (q(model::kXDot) >= until_speed) return;
    const double f_zb = 8.0 * (theta_d - q(model::kTheta)) - 1.0 * q(model::kThetaDot);
    const double f_xb = (p.mg_eff_n + 3.0 * q(model::kZDot)) / std::max(0.3, std::sin(q(model::kTheta)));
    sim->SetCommand(model::InputVector(f_xb, f_zb));
    hold->SetInput(sim->command());
    sim->Step(dt);
    if (k % 5 == 4) hold->OnMeasurement(sim->time_s(), sim->Measure());
  }
}

// What a hold flight did.
struct HoldFlight {
  double engage_pitch_error_deg = 0.0;  // theta - pi/2 when the hold engaged
  double engage_speed_mps = 0.0;
  double max_pitch_error_deg = 0.0;  // |theta - pi/2| over the hold
  double max_travel_m = 0.0;         // |x - x at engagement| over the hold
  double z_min = 1e9, z_max = -1e9;  // the vertical excursion
  StateVector final_state;
  bool commanded_every_step = true;
};

// The plant (default sim: noise, quantisation, actuator lag, the stand) flown by the hold
// alone for `seconds` from its state now; the law at 1 kHz, measurements at 200 Hz.
HoldFlight FlyHold(Simulator* sim, HoverHold* hold, double seconds) {
  HoldFlight f;
  EXPECT_TRUE(hold->Engage(sim->time_s()));
  const double x0 = sim->truth()(model::kX);
  f.engage_pitch_error_deg = (sim->truth()(model::kTheta) - kPi / 2) * 180 / kPi;
  f.engage_speed_mps = sim->truth()(model::kXDot);
  const double dt = 0.001;
  for (int k = 0; k < static_cast<int>(seconds / dt); ++k) {
    const std::optional<model::InputVector> u = hold->Command(sim->time_s());
    if (!u) {
      f.commanded_every_step = false;
      break;
    }
    sim->SetCommand(*u);
    hold->SetInput(sim->command());
    sim->Step(dt);
    if (k % 5 == 4) hold->OnMeasurement(sim->time_s(), sim->Measure());
    const StateVector& q = sim->truth();
    f.max_pitch_error_deg =
        std::max(f.max_pitch_error_deg, std::abs(model::WrapAngle(q(model::kTheta) - kPi / 2)) * 180 / kPi);
    f.max_travel_m = std::max(f.max_travel_m, std::abs(q(model::kX) - x0));
    f.z_min = std::min(f.z_min, q(model::kZ));
    f.z_max = std::max(f.z_max, q(model::kZ));
  }
  f.final_state = sim->truth();
  return f;
}

// A plant at hover at (x, z) whose hold has fused `settle_s` of measurements.
Simulator HoveringAt(double x, double z, HoverHold* hold, double settle_s = 0.5) {
  SimConfig c;
  c.initial_state = model::DuctedFan::HoverState(x, z);
  Simulator sim(c);
  FlyPitch(&sim, hold, kPi / 2, settle_s);
  return sim;
}

TEST(HoverHoldTest, HoldsAHoveringVehicleWhereItIs) {
  // Given a vehicle in hover at (0.4, -0.1) when the commands stop
  HoverHold hold{HoverHoldConfig{}};
  Simulator sim = HoveringAt(0.4, -0.1, &hold);
  const HoldFlight f = FlyHold(&sim, &hold, 10.0);
  // Then the hold point is where it was, and it stays there, upright
  EXPECT_NEAR(hold.hold_x_m(), 0.4, 0.01);
  EXPECT_NEAR(hold.hold_z_m(), -0.1, 0.01);
  EXPECT_TRUE(f.commanded_every_step);
  EXPECT_LT(f.max_travel_m, 0.02);
  EXPECT_LT(f.max_pitch_error_deg, 2.0);
  EXPECT_NEAR(f.final_state(model::kX), 0.4, 0.01);
  EXPECT_NEAR(f.final_state(model::kZ), -0.1, 0.01);
}

// The hold engaged in flight at `speed` [m/s] along x, pitched `pitch_deg` from upright
// (negative: tilted into the motion, as while accelerating; positive: braking).
HoldFlight BrakeFrom(double speed, double pitch_deg, HoverHold* hold) {
  Simulator sim = HoveringAt(-4.0, 0.0, hold);
  FlyPitch(&sim, hold, kPi / 2 - 25 * kPi / 180, 10.0, speed);  // accelerate
  FlyPitch(&sim, hold, kPi / 2 + pitch_deg * kPi / 180, 0.3);    // and take the pitch
  return FlyHold(&sim, hold, 12.0);
}

// v^2 / (2 a): the distance a stop at the deceleration a 30 deg pitch gives takes [m].
double StoppingDistance30Deg(double speed_mps) {
  const double a = model::DuctedFanParams{}.GravityEff() * std::tan(kPi / 6);
  return speed_mps * speed_mps / (2.0 * a);
}

TEST(HoverHoldTest, BrakesAVehicleInFlightToAHoverInsideTheStandWithoutTippingOver) {
  for (const double speed : {1.5, 3.0}) {
    for (const double pitch_deg : {-20.0, 0.0, 20.0}) {
      SCOPED_TRACE(testing::Message() << speed << " m/s, pitched " << pitch_deg << " deg");
      // Given the vehicle crossing the stand at 1.5 or 3 m/s (the 6 m maneuver's top
      // speed), pitched, when the commands stop
      HoverHold hold{HoverHoldConfig{}};
      const HoldFlight f = BrakeFrom(speed, pitch_deg, &hold);
      // Then it brakes and hovers where it stopped, inside the stand's vertical travel,
      // pitched at most a few degrees past its pitch at engagement or the 26 deg braking
      // attitude, within twice the distance a 30 deg pitch allows
      EXPECT_TRUE(f.commanded_every_step);
      EXPECT_LT(f.max_pitch_error_deg, std::max(std::abs(f.engage_pitch_error_deg), 26.0) + 14.0);
      EXPECT_GT(f.z_min, -1.0);
      EXPECT_LT(f.z_max, 1.0);
      EXPECT_LT(f.max_travel_m, 2.0 * StoppingDistance30Deg(f.engage_speed_mps));
      EXPECT_NEAR(f.final_state(model::kX), hold.hold_x_m(), 0.05);
      EXPECT_NEAR(f.final_state(model::kXDot), 0.0, 0.05);
      EXPECT_NEAR(f.final_state(model::kTheta), kPi / 2, 2 * kPi / 180);
    }
  }
}

TEST(HoverHoldTest, TheBrakingReferenceStartsWhereTheVehicleIsAndStopsItExactly) {
  // Given a hold engaged on an estimate moving at 1 m/s
  HoverHold hold{HoverHoldConfig{}};
  Simulator sim = HoveringAt(0.0, 0.0, &hold);
  FlyPitch(&sim, &hold, kPi / 2 - 25 * kPi / 180, 10.0, 1.0);
  ASSERT_TRUE(hold.Engage(sim.time_s()));
  // Then the reference starts at the estimate, with the attitude the vehicle flies
  const HoverHold::Reference r0 = hold.ReferenceAt(sim.time_s());
  EXPECT_NEAR(r0.state(model::kX), hold.estimate()(model::kX), 1e-9);
  EXPECT_NEAR(r0.state(model::kXDot), hold.estimate()(model::kXDot), 1e-9);
  EXPECT_NEAR(r0.state(model::kTheta), sim.truth()(model::kTheta), 3 * kPi / 180);
  // and ends at rest, upright, with the hover thrust, where hold_x_m() says
  const HoverHold::Reference r1 = hold.ReferenceAt(sim.time_s() + 30.0);
  EXPECT_NEAR(r1.state(model::kX), hold.hold_x_m(), 1e-9);
  EXPECT_DOUBLE_EQ(r1.state(model::kXDot), 0.0);
  EXPECT_NEAR(r1.state(model::kTheta), kPi / 2, 1e-12);
  EXPECT_NEAR(r1.input(0), model::DuctedFanParams{}.mg_eff_n, 1e-9);
  // and its velocity is the integral of its acceleration, its position of its velocity
  double x_prev = r0.state(model::kX);
  double v_prev = r0.state(model::kXDot);
  for (double t = 0.01; t < 5.0; t += 0.01) {
    const HoverHold::Reference r = hold.ReferenceAt(sim.time_s() + t);
    EXPECT_NEAR(r.state(model::kX) - x_prev, 0.5 * (r.state(model::kXDot) + v_prev) * 0.01, 1e-4) << t;
    x_prev = r.state(model::kX);
    v_prev = r.state(model::kXDot);
  }
}

TEST(HoverHoldTest, TakesOverSmoothlyFromACommandHeldOverTheTimeout) {
  // io_bridge keeps applying the last command until its timeout (120 ms): an F_Zb meant for
  // one 5 ms period then spins the fan up before the hold engages.
  for (const double f_zb : {-0.36, 1.0}) {
    SCOPED_TRACE(f_zb);
    HoverHold hold{HoverHoldConfig{}};
    Simulator sim = HoveringAt(0.0, 0.0, &hold);
    for (int k = 0; k < 120; ++k) {
      sim.SetCommand(model::InputVector(4.0, f_zb));
      hold.SetInput(sim.command());
      sim.Step(0.001);
      if (k % 5 == 4) hold.OnMeasurement(sim.time_s(), sim.Measure());
    }
    const HoldFlight f = FlyHold(&sim, &hold, 5.0);
    // Then the hold arrests it: within 2 deg and 2 cm for the 0.36 N the rig's tracker last
    // sent when its link was cut, 7 deg and 7 cm for 1 N
    EXPECT_LT(f.max_pitch_error_deg, std::abs(f_zb) < 0.5 ? 2.0 : 7.0);
    EXPECT_LT(f.max_travel_m, std::abs(f_zb) < 0.5 ? 0.02 : 0.07);
  }
}

TEST(HoverHoldTest, TheHoldPointStaysInsideTheStandsTravel) {
  // Given a vehicle hovering 5 cm from the stand's lower end (z = 1 m, down)
  HoverHold hold{HoverHoldConfig{}};
  Simulator sim = HoveringAt(0.0, 0.95, &hold);
  FlyHold(&sim, &hold, 0.1);
  // Then the hold point is z_margin inside it
  EXPECT_DOUBLE_EQ(hold.hold_z_m(), 1.0 - HoverHoldConfig{}.z_margin_m);
}

TEST(HoverHoldTest, WithoutRecentMeasurementsTheEstimateIsNotFlown) {
  // Given a hold engaged on a converged estimate
  HoverHoldConfig c;
  c.measurement_timeout_s = 0.3;
  HoverHold hold(c);
  EXPECT_FALSE(hold.Usable(0.0));
  EXPECT_FALSE(hold.Engage(0.0));  // nothing measured yet
  EXPECT_FALSE(hold.Command(0.0).has_value());
  const model::PositionVector y(0.0, 0.0, kPi / 2);
  for (int k = 0; k <= 20; ++k) hold.OnMeasurement(0.005 * k, y);
  ASSERT_TRUE(hold.Engage(0.1));
  EXPECT_TRUE(hold.Command(0.1).has_value());
  // When the measurements stop: flown up to the timeout, not after
  EXPECT_TRUE(hold.Command(0.1 + 0.29).has_value());
  EXPECT_FALSE(hold.Command(0.1 + 0.31).has_value());
  EXPECT_FALSE(hold.Usable(0.41));
  // and a non-finite measurement does not count as one
  hold.OnMeasurement(0.42, model::PositionVector(std::nan(""), 0.0, kPi / 2));
  EXPECT_FALSE(hold.Usable(0.42));
  // A measurement again: flown again
  hold.OnMeasurement(0.43, y);
  EXPECT_TRUE(hold.Command(0.43).has_value());
}

TEST(HoverHoldTest, AReadingBeyondTheStandIsAGlitchNotAnEstimate) {
  // Given a hold that has measured nothing yet, when the first reading is far off the
  // stand's travel, it does not set the estimate
  HoverHoldConfig c;
  HoverHold hold(c);
  EXPECT_EQ(hold.OnMeasurement(0.0, model::PositionVector(0.0, 1e300, kPi / 2)),
            estimator::MeasurementStatus::kRejectedGate);
  EXPECT_EQ(hold.OnMeasurement(0.005, model::PositionVector(0.0, c.z_max_m + 0.2, kPi / 2)),
            estimator::MeasurementStatus::kRejectedGate);
  EXPECT_FALSE(hold.Usable(0.005));
  // Resting at the stand's end is a reading like any other
  EXPECT_EQ(hold.OnMeasurement(0.01, model::PositionVector(0.0, c.z_max_m, kPi / 2)),
            estimator::MeasurementStatus::kInitialized);
  EXPECT_TRUE(hold.Usable(0.01));
}

TEST(HoverHoldTest, TheCommandStaysWithinTheActuatorLimits) {
  // Given a hold engaged at the origin and an estimate pulled 3 m and 60 deg off it
  HoverHold hold{HoverHoldConfig{}};
  const model::PositionVector at_origin(0.0, 0.0, kPi / 2);
  for (int k = 0; k <= 20; ++k) hold.OnMeasurement(0.005 * k, at_origin);
  ASSERT_TRUE(hold.Engage(0.1));
  for (int k = 0; k < 40; ++k) hold.OnMeasurement(0.1 + 0.005 * k, model::PositionVector(3.0, 0.5, kPi / 2 + 1.0));
  const std::optional<model::InputVector> u = hold.Command(0.3);
  ASSERT_TRUE(u.has_value());
  const HoverHoldConfig c;
  EXPECT_TRUE((u->array() >= c.u_min.array()).all() && (u->array() <= c.u_max.array()).all());
}

TEST(HoverHoldTest, RefusesABadConfig) {
  HoverHoldConfig c;
  c.max_position_error_m = 0.0;
  EXPECT_THROW(HoverHold{c}, std::invalid_argument);
  c = HoverHoldConfig{};
  c.z_margin_m = 1.0;  // leaves nothing of a 2 m travel
  EXPECT_THROW(HoverHold{c}, std::invalid_argument);
  c = HoverHoldConfig{};
  c.u_max = model::InputVector(3.0, 4.0);  // below the 4 N hover thrust
  EXPECT_THROW(HoverHold{c}, std::invalid_argument);
  c = HoverHoldConfig{};
  c.ekf.gate_chi2 = -1.0;
  try {
    HoverHold{c};
    FAIL() << "a bad EKF config was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("config.ekf.gate_chi2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace harrier::io_bridge
