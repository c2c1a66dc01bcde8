#pragma once
// Internal: Levenberg-Marquardt damping as ceres::TinySolver's, shared by the SQP and
// least-squares back ends: the damping u scales diag(J'J), clamped (the Marquardt
// scaling), and follows the ratio of actual to predicted decrease of an accepted step.
#include <Eigen/Core>
#include <algorithm>

namespace harrier::ntg {

inline Eigen::VectorXd MarquardtScale(const Eigen::MatrixXd& jtj) {
  return jtj.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
}

inline double DampingAfterAcceptedStep(double damping, double ratio) {
  const double t = 2.0 * std::min(ratio, 1.0) - 1.0;
  return std::max(damping * std::max(1.0 / 3.0, 1.0 - t * t * t), 1e-12);
}

}  // namespace harrier::ntg
