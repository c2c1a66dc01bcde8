#pragma once
// CLF terminal cost of the paper's hover MPC (eq. 21):
//   V(x) = gamma x_hat' P x_hat,  x_hat = x - x_eq = (x, z, theta - pi/2, x', z', theta')
// with P the stabilising solution of the CARE of the ducted fan linearised at hover
// (model::SolveCare) for the weights Q, R of q(x, u) = 1/2 x_hat'Q x_hat + 1/2 u_hat'R u_hat.
// gamma = 1/2 would be the LQR cost-to-go; the paper uses the relaxed gamma = 0.075.
// As a least-squares residual: V = 1/2 |sqrt(2 gamma) L' x_hat|^2 with P = L L'.
#include <string>

#include <Eigen/Core>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::planner {

struct HoverClf {
  model::StateMatrix P = model::StateMatrix::Zero();
  model::StateMatrix residual_matrix = model::StateMatrix::Zero();  // sqrt(2 gamma) L'
  double gamma = 0.075;
  model::Linearization linearization;  // (A, B) at hover, by automatic differentiation
  bool ok = false;
  std::string message;
};

/// Never throws; check ok.
HoverClf ComputeHoverClf(const model::DuctedFanParams& params,
                         const Eigen::Matrix<double, 6, 1>& q_diag,
                         const Eigen::Vector2d& r_diag, double gamma);

}  // namespace harrier::planner
