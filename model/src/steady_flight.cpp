#include "harrier/model/steady_flight.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "harrier/model/angle.hpp"

namespace harrier::model {
namespace {

constexpr double kMaxContinuationStep = 0.25;  // [m/s]
constexpr int kNewtonIterations = 30;
constexpr double kTolerance = 1e-10;           // [m/s^2, rad/s^2]

StateVector LevelState(double theta, double velocity_mps) {
  StateVector q = StateVector::Zero();
  q(kTheta) = theta;
  q(kXDot) = velocity_mps;
  return q;
}

}  // namespace

StateVector SteadyFlight::State(double x_m, double z_m, double velocity_mps) const {
  StateVector q = LevelState(theta_rad, velocity_mps);
  q(kX) = x_m;
  q(kZ) = z_m;
  return q;
}

InputVector TranslationalBalanceInput(const DuctedFanParams& p, const StateVector& q) {
  // m x'' = -F_Xa + c F_Xb + s F_Zb,  m z'' = m g_eff - F_Za - s F_Xb + c F_Zb.
  const double s = std::sin(q(kTheta));
  const double c = std::cos(q(kTheta));
  const Eigen::Matrix<double, 3, 1> aero = DuctedFanAeroLoads(p, q(kTheta), q(kXDot), q(kZDot));
  const double bx = aero(0);                // c F_Xb + s F_Zb
  const double bz = aero(1) - p.mg_eff_n;   // -s F_Xb + c F_Zb
  return InputVector(c * bx - s * bz, s * bx + c * bz);
}

SteadyFlight SolveSteadyFlight(const DuctedFanParams& params, double velocity_mps) {
  SteadyFlight out;
  if (!std::isfinite(velocity_mps)) {
    out.message = "velocity is not finite";
    return out;
  }
  const DuctedFan fan(params);
  Eigen::Vector3d y(kPi / 2, params.mg_eff_n, 0.0);  // (theta, F_Xb, F_Zb)
  const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(velocity_mps) / kMaxContinuationStep)));
  for (int k = 1; k <= steps; ++k) {
    const double v = velocity_mps * k / steps;
    bool converged = false;
    for (int it = 0; it < kNewtonIterations && !converged; ++it) {
      const StateVector q = LevelState(y(0), v);
      const InputVector u(y(1), y(2));
      const Eigen::Vector3d acc = fan.Derivative(q, u).tail<3>();
      if (acc.cwiseAbs().maxCoeff() < kTolerance) {
        converged = true;
        break;
      }
      const Linearization lin = fan.Linearize(q, u);
      Eigen::Matrix3d jac;
      jac.col(0) = lin.A.block<3, 1>(3, kTheta);
      jac.rightCols<2>() = lin.B.bottomRows<3>();
      const Eigen::FullPivLU<Eigen::Matrix3d> lu(jac);
      if (!lu.isInvertible()) {
        out.message = "singular Jacobian at v = " + std::to_string(v) + " m/s";
        return out;
      }
      y -= lu.solve(acc);
      if (!y.allFinite()) break;
    }
    if (!converged) {
      out.message = "no steady flight found at v = " + std::to_string(v) + " m/s";
      return out;
    }
  }
  out.ok = true;
  out.theta_rad = y(0);
  out.input = InputVector(y(1), y(2));
  return out;
}

}  // namespace harrier::model
