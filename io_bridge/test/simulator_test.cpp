#include "harrier/io_bridge/simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>

namespace harrier::io_bridge {
namespace {

using model::InputVector;
using model::PositionVector;
using model::StateVector;

SimConfig NoiseFree() {
  SimConfig c;
  c.position_noise_sigma_m = 0.0;
  c.theta_noise_sigma_rad = 0.0;
  c.position_quantum_m = 0.0;
  c.theta_quantum_rad = 0.0;
  return c;
}

TEST(SimulatorTest, HoverInputKeepsHover) {
  // Given the default plant at hover with the hover command
  Simulator sim(NoiseFree());
  ASSERT_TRUE(sim.SetCommand(sim.model().HoverInput()));
  // When stepping 5 s at the 200 Hz control period
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(sim.Step(0.005));
  // Then the truth is still the hover state
  EXPECT_NEAR(sim.time_s(), 5.0, 1e-9);
  EXPECT_LT((sim.truth() - model::DuctedFan::HoverState(0, 0)).norm(), 1e-9);
  EXPECT_NEAR(sim.applied()(0), 4.0, 1e-12);
}

TEST(SimulatorTest, APayloadInFlightMakesTheHoverInputSink) {
  // Given hover with the hover input, and a 15 % payload at t = 1 s
  SimConfig c = NoiseFree();
  c.payload_at_s = 1.0;
  c.payload_fraction = 0.15;
  Simulator sim(c);
  ASSERT_TRUE(sim.SetCommand(sim.model().HoverInput()));
  for (int k = 0; k < 1000; ++k) sim.Step(0.001);
  // Then until then it hovers
  EXPECT_TRUE(sim.payload_on());
  EXPECT_NEAR(sim.truth()(model::kZ), 0.0, 1e-9);
  // And after it, it sinks (z down) at g_eff f / (1 + f): 0.5 a t^2 after 0.5 s
  for (int k = 0; k < 500; ++k) sim.Step(0.001);
  const double a = c.fan.GravityEff() * 0.15 / 1.15;
  EXPECT_NEAR(sim.truth()(model::kZ), 0.5 * a * 0.25, 1e-4);
}

TEST(SimulatorTest, ActuatorLagStepResponseMatchesTau) {
  // Given the default plant at hover and a thrust step from 4 N to 10 N
  SimConfig c = NoiseFree();
  Simulator sim(c);
  const double u0 = sim.applied()(0);
  const double u1 = 10.0;
  ASSERT_TRUE(sim.SetCommand(InputVector(u1, 0.0)));
  // When one time constant passes
  sim.Step(c.actuator_tau_s);
  // Then the actuator covered 1 - 1/e of the step
  const double expected = u1 + (u0 - u1) * std::exp(-1.0);
  EXPECT_NEAR(sim.applied()(0), expected, 1e-6);
  sim.Step(4.0 * c.actuator_tau_s);
  EXPECT_NEAR(sim.applied()(0), u1 + (u0 - u1) * std::exp(-5.0), 1e-6);
}

TEST(SimulatorTest, CommandIsClampedToLimits) {
  SimConfig c = NoiseFree();
  Simulator sim(c);
  ASSERT_TRUE(sim.SetCommand(InputVector(50.0, -9.0)));
  EXPECT_DOUBLE_EQ(sim.command()(0), c.u_max(0));
  EXPECT_DOUBLE_EQ(sim.command()(1), c.u_min(1));
  ASSERT_TRUE(sim.SetCommand(InputVector(-3.0, 9.0)));
  EXPECT_DOUBLE_EQ(sim.command()(0), c.u_min(0));
  EXPECT_DOUBLE_EQ(sim.command()(1), c.u_max(1));
  sim.Step(1.0);
  EXPECT_LE(sim.applied()(1), c.u_max(1) + 1e-12);
}

TEST(SimulatorTest, NanCommandRefused) {
  Simulator sim(NoiseFree());
  ASSERT_TRUE(sim.SetCommand(InputVector(5.0, 0.5)));
  EXPECT_FALSE(sim.SetCommand(InputVector(std::nan(""), 0.0)));
  EXPECT_FALSE(sim.SetCommand(InputVector(1.0, INFINITY)));
  EXPECT_EQ(sim.command(), InputVector(5.0, 0.5));
  EXPECT_FALSE(sim.Step(std::nan("")));
  EXPECT_FALSE(sim.Step(-0.1));
  EXPECT_EQ(sim.time_s(), 0.0);
}

TEST(SimulatorTest, MeasurementsDeterministicPerSeed) {
  SimConfig c;
  c.seed = 42;
  Simulator a(c), b(c);
  c.seed = 43;
  Simulator other(c);
  bool any_difference = false;
  for (int i = 0; i < 100; ++i) {
    const PositionVector ya = a.Measure();
    EXPECT_EQ(ya, b.Measure());
    if (ya != other.Measure()) any_difference = true;
  }
  EXPECT_TRUE(any_difference);
}

TEST(SimulatorTest, QuantizationStepVisible) {
  // Given coarse steps and noise so the samples spread over several steps
  SimConfig c;
  c.position_quantum_m = 0.01;
  c.position_noise_sigma_m = 0.02;
  c.theta_quantum_rad = 0.05;
  c.theta_noise_sigma_rad = 0.1;
  Simulator sim(c);
  std::set<long> distinct;
  for (int i = 0; i < 200; ++i) {
    const PositionVector y = sim.Measure();
    // Then every sample is an integer multiple of the step
    for (int k = 0; k < 3; ++k) {
      const double step = k < 2 ? c.position_quantum_m : c.theta_quantum_rad;
      const double ratio = y(k) / step;
      EXPECT_NEAR(ratio, std::round(ratio), 1e-9);
    }
    distinct.insert(std::lround(y(0) / c.position_quantum_m));
  }
  EXPECT_GT(distinct.size(), 3u);
}

TEST(SimulatorTest, NoiseHasConfiguredSigma) {
  SimConfig c;
  c.position_quantum_m = 0.0;
  c.theta_quantum_rad = 0.0;
  Simulator sim(c);
  double sum2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) sum2 += std::pow(sim.Measure()(0), 2);
  EXPECT_NEAR(std::sqrt(sum2 / n), c.position_noise_sigma_m, 0.05 * c.position_noise_sigma_m);
}

TEST(SimulatorTest, StandEndStopIsInelastic) {
  // Given no thrust: the fan falls (z down) onto the lower end of the stand
  SimConfig c = NoiseFree();
  Simulator sim(c);
  sim.SetCommand(InputVector(0.0, 0.0));
  sim.Step(3.0);
  EXPECT_DOUBLE_EQ(sim.truth()(model::kZ), c.z_max_m);
  EXPECT_DOUBLE_EQ(sim.truth()(model::kZDot), 0.0);
}

TEST(SimulatorTest, DisturbanceAccelerates) {
  SimConfig c = NoiseFree();
  c.disturbance = Eigen::Vector3d(0.22, 0.0, 0.0);  // 0.1 m/s^2 on 2.2 kg
  Simulator sim(c);
  sim.Step(0.1);
  EXPECT_NEAR(sim.truth()(model::kXDot), 0.01, 1e-3);
}

TEST(SimulatorTest, InvalidConfigThrowsWithFieldName) {
  SimConfig c;
  c.actuator_tau_s = -1.0;
  try {
    Simulator sim(c);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Simulator(): actuator_tau_s = -1"), std::string::npos)
        << e.what();
  }
  c = SimConfig{};
  c.fan.mass_kg = 0.0;
  EXPECT_NE(c.Validate().find("fan.mass_kg"), std::string::npos);
  c = SimConfig{};
  c.z_max_m = -2.0;
  EXPECT_NE(c.Validate().find("z_max_m"), std::string::npos);
}

}  // namespace
}  // namespace harrier::io_bridge
