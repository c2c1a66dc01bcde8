#include "harrier/planner/clf.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <ceres/jet.h>

#include "harrier/model/angle.hpp"
#include "harrier/model/lqr.hpp"

namespace harrier::planner {

HoverClf ComputeHoverClf(const model::DuctedFanParams& params,
                         const Eigen::Matrix<double, 6, 1>& q_diag,
                         const Eigen::Vector2d& r_diag, double gamma) {
  HoverClf clf;
  clf.gamma = gamma;
  // Linearise dq/dt = (q', accelerations(q, u)) at hover with forward-mode AD.
  using Jet = ceres::Jet<double, 8>;
  Eigen::Matrix<Jet, 6, 1> q;
  Eigen::Matrix<Jet, 2, 1> u;
  const double hover[6] = {0, 0, model::kPi / 2, 0, 0, 0};
  for (int i = 0; i < 6; ++i) q(i) = Jet(hover[i], i);
  u(0) = Jet(params.mg_eff_n, 6);
  u(1) = Jet(0.0, 7);
  const Eigen::Matrix<Jet, 3, 1> acc = model::DuctedFanAccelerations(params, q, u);
  clf.linearization.A.setZero();
  clf.linearization.B.setZero();
  for (int i = 0; i < 3; ++i) clf.linearization.A(i, 3 + i) = 1.0;
  for (int i = 0; i < 3; ++i) {
    clf.linearization.A.row(3 + i) = acc(i).v.head<6>().transpose();
    clf.linearization.B.row(3 + i) = acc(i).v.tail<2>().transpose();
  }
  const model::CareResult care =
      model::SolveCare(clf.linearization.A, clf.linearization.B,
                       Eigen::MatrixXd(q_diag.asDiagonal()), Eigen::MatrixXd(r_diag.asDiagonal()));
  if (!care.ok) {
    clf.message = "ComputeHoverClf(): CARE failed: " + care.message;
    return clf;
  }
  clf.P = 0.5 * (care.P + care.P.transpose());
  const Eigen::LLT<model::StateMatrix> llt(clf.P);
  if (llt.info() != Eigen::Success) {
    clf.message = "ComputeHoverClf(): P is not positive definite";
    return clf;
  }
  clf.residual_matrix = std::sqrt(2.0 * gamma) * model::StateMatrix(llt.matrixU());
  clf.ok = true;
  return clf;
}

}  // namespace harrier::planner
