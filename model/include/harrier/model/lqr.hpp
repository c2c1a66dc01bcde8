#pragma once
// Continuous-time LQR, paper eq. (8)-(9):
//   minimise int x'Qx + u'Ru dt s.t. x' = Ax + Bu  ->  A'P + PA - P B R^-1 B' P + Q = 0,
//   u = -K x with K = R^-1 B' P.
// The CARE is solved by the Hamiltonian matrix-sign-function iteration (Roberts 1971,
// with determinant scaling), then refined by Newton-Kleinman steps; the result reports
// the relative residual so callers can refuse a bad solution.
#include <string>

#include <Eigen/Core>

namespace harrier::model {

struct CareResult {
  Eigen::MatrixXd P;  // stabilising solution, symmetric positive semidefinite
  Eigen::MatrixXd K;  // R^-1 B' P
  double residual = 0.0;  // ||A'P + PA - PBR^-1B'P + Q||_F / max(1, ||Q||_F)
  bool ok = false;
  std::string message;    // why not ok
};

/// Solves the CARE. Never throws; check result.ok.
CareResult SolveCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                     const Eigen::Ref<const Eigen::MatrixXd>& B,
                     const Eigen::Ref<const Eigen::MatrixXd>& Q,
                     const Eigen::Ref<const Eigen::MatrixXd>& R);

/// Residual of the CARE for a candidate P (Frobenius norm, unscaled).
double CareResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& P);

}  // namespace harrier::model
