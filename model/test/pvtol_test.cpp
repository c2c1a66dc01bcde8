#include "harrier/model/pvtol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "harrier/model/integrator.hpp"
#include "test_util.hpp"

namespace harrier::model {
namespace {

using testing::MatricesNear;

struct FlatCase {
  StateVector q;
  InputVector u, u_dot, u_ddot;
};

std::vector<FlatCase> FlatCases() {
  std::vector<FlatCase> cases;
  FlatCase c;
  c.q << 0.0, 0.0, 0.0, 0.0, 0.0, 0.0;
  c.u << 0.0, 39.2;
  c.u_dot << 0.0, 0.0;
  c.u_ddot << 0.0, 0.0;
  cases.push_back(c);
  c.q << 1.0, -2.0, 0.3, 0.5, -0.4, 0.8;
  c.u << 1.5, 45.0;
  c.u_dot << -2.0, 3.0;
  c.u_ddot << 4.0, -6.0;
  cases.push_back(c);
  c.q << -0.5, 3.0, -1.1, -2.0, 1.0, -1.5;
  c.u << -3.0, 25.0;
  c.u_dot << 1.0, -10.0;
  c.u_ddot << -5.0, 20.0;
  cases.push_back(c);
  c.q << 2.0, 1.0, 2.0, 0.0, 3.0, 2.5;  // beyond +-pi/2, positive thrust branch
  c.u << 0.5, 80.0;
  c.u_dot << 0.3, 1.0;
  c.u_ddot << 0.0, 2.0;
  cases.push_back(c);
  return cases;
}

PvtolParams Undamped() {
  PvtolParams p;
  p.damping_n_s_m = 0.0;
  return p;
}

TEST(PvtolTest, JacobiansMatchFiniteDifferences) {
  const Pvtol pvtol;  // with damping
  constexpr double h = 1e-6;
  for (const FlatCase& c : FlatCases()) {
    const Linearization lin = pvtol.Linearize(c.q, c.u);
    for (int j = 0; j < kStateDim; ++j) {
      StateVector dq = StateVector::Zero();
      dq(j) = h;
      const StateVector col =
          (pvtol.Derivative(c.q + dq, c.u) - pvtol.Derivative(c.q - dq, c.u)) / (2.0 * h);
      EXPECT_TRUE(MatricesNear(lin.A.col(j), col, 1e-6)) << "column " << j;
    }
    for (int j = 0; j < kInputDim; ++j) {
      InputVector du = InputVector::Zero();
      du(j) = h;
      const StateVector col =
          (pvtol.Derivative(c.q, c.u + du) - pvtol.Derivative(c.q, c.u - du)) / (2.0 * h);
      EXPECT_TRUE(MatricesNear(lin.B.col(j), col, 1e-6)) << "input column " << j;
    }
  }
}

TEST(PvtolTest, HoverIsEquilibrium) {
  const Pvtol pvtol;
  EXPECT_TRUE(MatricesNear(pvtol.Derivative(Pvtol::HoverState(1.0, 2.0), pvtol.HoverInput()),
                           StateVector::Zero(), 1e-12));
}

TEST(PvtolTest, FlatRoundTripRecoversStateAndInput) {
  // Given c = 0 and states with nonzero rates and input derivatives
  const Pvtol pvtol(Undamped());
  for (const FlatCase& c : FlatCases()) {
    // When mapped to flat outputs and back
    const FlatOutputs z = pvtol.FlatForward(c.q, c.u, c.u_dot, c.u_ddot);
    const FlatState back = pvtol.FlatReverse(z);
    // Then state and input are recovered
    EXPECT_TRUE(MatricesNear(back.state, c.q, 1e-10));
    EXPECT_TRUE(MatricesNear(back.input, c.u, 1e-9));
  }
}

TEST(PvtolTest, FlatOutputsSatisfyEq5) {
  const Pvtol pvtol(Undamped());
  const double g = pvtol.params().g_m_s2;
  for (const FlatCase& c : FlatCases()) {
    const FlatOutputs z = pvtol.FlatForward(c.q, c.u, c.u_dot, c.u_ddot);
    const double th = c.q(kTheta);
    EXPECT_NEAR(z(2, 0) * std::cos(th) + (z(2, 1) + g) * std::sin(th), 0.0, 1e-12);
  }
}

TEST(PvtolTest, FlatDerivativesMatchSimulation) {
  // Given the c = 0 dynamics driven by an input ramp u(t) = u + u_dot t + u_ddot t^2 / 2
  const Pvtol pvtol(Undamped());
  const FlatCase c = FlatCases()[1];
  auto input_at = [&](double t) -> InputVector {
    return c.u + c.u_dot * t + 0.5 * c.u_ddot * t * t;
  };
  auto input_dot_at = [&](double t) -> InputVector { return c.u_dot + c.u_ddot * t; };
  auto flat_at = [&](double t) {
    // Integrate finely to t (input held per tiny step, midpoint value).
    StateVector q = c.q;
    const int steps = 2000;
    const double dt = t / steps;
    for (int i = 0; i < steps && t != 0.0; ++i) q = Rk4Step(pvtol, q, input_at((i + 0.5) * dt), dt);
    return pvtol.FlatForward(q, input_at(t), input_dot_at(t), c.u_ddot);
  };
  // When differentiating z^(d) numerically in time
  const double h = 1e-3;
  const FlatOutputs z0 = flat_at(0.0);
  const FlatOutputs zp = flat_at(h);
  const FlatOutputs zm = flat_at(-h);
  // Then z^(d+1) matches the numerical derivative of z^(d)
  for (int d = 0; d < 4; ++d) {
    const Eigen::RowVector2d numeric = (zp.row(d) - zm.row(d)) / (2.0 * h);
    // O(h^2) truncation: relative tolerance.
    const double tol = 1e-5 * (1.0 + z0.row(d + 1).cwiseAbs().maxCoeff());
    EXPECT_TRUE(MatricesNear(numeric, z0.row(d + 1), tol)) << "derivative " << d;
  }
}

TEST(PvtolTest, ValidateRejectsBadParams) {
  PvtolParams p;
  EXPECT_EQ(p.Validate(), "");
  p.mass_kg = -4.0;
  EXPECT_NE(p.Validate().find("mass_kg = -4"), std::string::npos);
  EXPECT_THROW(Pvtol{p}, std::invalid_argument);
  p = PvtolParams{};
  p.damping_n_s_m = -0.1;
  EXPECT_NE(p.Validate().find("damping_n_s_m"), std::string::npos);
}

}  // namespace
}  // namespace harrier::model
