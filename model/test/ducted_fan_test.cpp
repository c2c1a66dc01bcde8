#include "harrier/model/ducted_fan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "harrier/model/angle.hpp"
#include "harrier/model/integrator.hpp"
#include "test_util.hpp"

namespace harrier::model {
namespace {

using testing::MatricesNear;

// Central finite differences of Derivative() with respect to q and u.
template <typename Model>
Linearization NumericLinearization(const Model& model, const StateVector& q, const InputVector& u) {
  constexpr double h = 1e-6;
  Linearization lin;
  for (int j = 0; j < kStateDim; ++j) {
    StateVector dq = StateVector::Zero();
    dq(j) = h;
    lin.A.col(j) = (model.Derivative(q + dq, u) - model.Derivative(q - dq, u)) / (2.0 * h);
  }
  for (int j = 0; j < kInputDim; ++j) {
    InputVector du = InputVector::Zero();
    du(j) = h;
    lin.B.col(j) = (model.Derivative(q, u + du) - model.Derivative(q, u - du)) / (2.0 * h);
  }
  return lin;
}

TEST(DuctedFanTest, HoverIsEquilibrium) {
  // Given the default fan at hover
  const DuctedFan fan;
  const StateVector q = DuctedFan::HoverState(0.3, -0.2);
  // Then the derivative vanishes
  EXPECT_TRUE(MatricesNear(fan.Derivative(q, fan.HoverInput()), StateVector::Zero(), 1e-12));
  EXPECT_DOUBLE_EQ(q(kTheta), 0.5 * kPi);
  EXPECT_DOUBLE_EQ(fan.HoverInput()(kU0), 4.0);
}

TEST(DuctedFanTest, JacobianAtHoverMatchesFiniteDifferences) {
  const DuctedFan fan;
  const StateVector q = DuctedFan::HoverState(0.0, 0.0);
  const Linearization lin = fan.Linearize(q, fan.HoverInput());
  const Linearization num = NumericLinearization(fan, q, fan.HoverInput());
  EXPECT_TRUE(MatricesNear(lin.A, num.A, 1e-6));
  EXPECT_TRUE(MatricesNear(lin.B, num.B, 1e-6));
  // The hover structure: x'' = -g_eff dtheta + u1 / m, z'' = -u0 / m, theta'' = r_f u1 / J.
  EXPECT_NEAR(lin.A(kXDot, kTheta), -fan.params().GravityEff(), 1e-12);
  EXPECT_NEAR(lin.B(kZDot, kU0), -1.0 / fan.params().mass_kg, 1e-12);
  EXPECT_NEAR(lin.B(kThetaDot, kU1), fan.params().r_f_m / fan.params().inertia_kg_m2, 1e-12);
}

TEST(DuctedFanTest, JacobianOffHoverWithVelocityMatchesFiniteDifferences) {
  // Given strong aerodynamics so the aero partials matter
  DuctedFanParams p;
  p.cl_alpha = 3.0;
  p.cd_alpha = 1.5;
  p.cm_alpha = -0.2;
  p.gyro_coeff = 0.05;
  const DuctedFan fan(p);
  std::vector<StateVector> states;
  std::vector<InputVector> inputs;
  StateVector q;
  q << 0.5, -0.3, 1.2, 2.0, -0.7, 0.4;
  states.push_back(q);
  inputs.emplace_back(5.0, 1.0);
  q << -1.0, 0.2, 0.3, -3.0, 1.5, -1.0;
  states.push_back(q);
  inputs.emplace_back(8.0, -2.0);
  q << 0.0, 0.0, 2.5, 0.1, 4.0, 2.0;
  states.push_back(q);
  inputs.emplace_back(2.0, 3.0);
  q << 2.0, 0.5, 1.5708, 6.0, 0.0, 0.0;  // forward flight near hover attitude
  states.push_back(q);
  inputs.emplace_back(4.0, 0.0);
  q << 0.0, 0.0, 1.4, 4e-4, -7e-4, 0.1;  // inside the V ~ v_eps smoothing region
  states.push_back(q);
  inputs.emplace_back(4.0, 0.2);
  for (size_t i = 0; i < states.size(); ++i) {
    SCOPED_TRACE(i);
    const Linearization lin = fan.Linearize(states[i], inputs[i]);
    const Linearization num = NumericLinearization(fan, states[i], inputs[i]);
    EXPECT_TRUE(MatricesNear(lin.A, num.A, 1e-6));
    EXPECT_TRUE(MatricesNear(lin.B, num.B, 1e-6));
  }
}

TEST(DuctedFanTest, AeroLoadsMatchLiftDragDefinition) {
  // Given a velocity away from zero, F_Xa = D cos(gamma) + L sin(gamma) etc. (eq. 20)
  const DuctedFan fan;
  const DuctedFanParams& p = fan.params();
  StateVector q = StateVector::Zero();
  q(kTheta) = 1.3;
  q(kXDot) = 3.0;
  q(kZDot) = -1.0;
  const double gamma = std::atan2(-q(kZDot), q(kXDot));
  const double alpha = q(kTheta) - gamma;
  const double v2 = q(kXDot) * q(kXDot) + q(kZDot) * q(kZDot);
  const double qs = 0.5 * p.rho_kg_m3 * v2 * p.wing_area_m2;
  const double lift = qs * p.cl_alpha * std::sin(alpha) * std::cos(alpha);
  const double drag = qs * (p.cd0 + p.cd_alpha * std::sin(alpha) * std::sin(alpha));
  const double moment = qs * p.chord_m * p.cm_alpha * std::sin(alpha) * std::cos(alpha);
  const Eigen::Vector3d expected(drag * std::cos(gamma) + lift * std::sin(gamma),
                                 -drag * std::sin(gamma) + lift * std::cos(gamma), moment);
  // Then they agree up to the O(v_eps^2) smoothing
  EXPECT_TRUE(MatricesNear(fan.AeroLoads(q), expected, 1e-6));
}

TEST(DuctedFanTest, Rk4HoverStaysPut) {
  const DuctedFan fan;
  StateVector q = DuctedFan::HoverState(1.0, 0.0);
  for (int i = 0; i < 1000; ++i) q = Rk4Step(fan, q, fan.HoverInput(), 1e-3);
  EXPECT_TRUE(MatricesNear(q, DuctedFan::HoverState(1.0, 0.0), 1e-12));
}

TEST(DuctedFanTest, ValidateRejectsBadParams) {
  DuctedFanParams p;
  EXPECT_EQ(p.Validate(), "");
  p.mass_kg = -1.0;
  EXPECT_NE(p.Validate().find("mass_kg = -1"), std::string::npos) << p.Validate();
  EXPECT_THROW(DuctedFan{p}, std::invalid_argument);
  p = DuctedFanParams{};
  p.inertia_kg_m2 = std::nan("");
  EXPECT_NE(p.Validate().find("inertia_kg_m2"), std::string::npos);
  p = DuctedFanParams{};
  p.cd0 = -0.5;
  EXPECT_NE(p.Validate().find("cd0"), std::string::npos);
  try {
    p = DuctedFanParams{};
    p.r_f_m = 0.0;
    DuctedFan fan(p);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("DuctedFan(): r_f_m = 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace harrier::model
