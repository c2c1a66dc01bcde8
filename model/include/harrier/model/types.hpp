#pragma once
// State and input layout shared by the ducted fan (paper eq. 20) and the PVTOL (eq. 3).
//
//   state q = (x, z, theta, x_dot, z_dot, theta_dot)   [m, m, rad, m/s, m/s, rad/s]
//   input u = (u0, u1)                                   [N, N]
//
// Ducted fan: world frame with z pointing DOWN (gravity along +z, as in eq. 20),
// theta = pi/2 at hover (fan axis vertical), u = (F_Xb, F_Zb) body forces.
// PVTOL: the paper's (x, y, theta) with y pointing UP, theta = 0 at hover,
// u = (f1, f2) = (lateral force at distance r, thrust along the axis).
#include <Eigen/Core>

namespace harrier::model {

constexpr int kStateDim = 6;
constexpr int kInputDim = 2;
constexpr int kPositionDim = 3;

/// Index layout of the state vector.
enum StateIndex : int { kX = 0, kZ = 1, kTheta = 2, kXDot = 3, kZDot = 4, kThetaDot = 5 };
/// Index layout of the input vector.
enum InputIndex : int { kU0 = 0, kU1 = 1 };

using StateVector = Eigen::Matrix<double, kStateDim, 1>;
using InputVector = Eigen::Matrix<double, kInputDim, 1>;
using StateMatrix = Eigen::Matrix<double, kStateDim, kStateDim>;
using InputMatrix = Eigen::Matrix<double, kStateDim, kInputDim>;
using PositionVector = Eigen::Matrix<double, kPositionDim, 1>;

/// Jacobian linearization dq/dt ~ A (q - q0) + B (u - u0) about (q0, u0).
struct Linearization {
  StateMatrix A;
  InputMatrix B;
};

}  // namespace harrier::model
