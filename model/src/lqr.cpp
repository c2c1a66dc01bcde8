#include "harrier/model/lqr.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace harrier::model {
namespace {

using Eigen::MatrixXd;

constexpr int kMaxSignIterations = 100;
constexpr double kSignTolerance = 1e-10;  // Newton-Kleinman polishes the rest
constexpr int kMaxNewtonIterations = 20;

// Solves A'X + XA = -C for X by the Kronecker form (I (x) A' + A' (x) I) vec(X) = -vec(C).
// Dense O(n^6), fine for the n <= 10 systems here. Returns false if singular.
bool SolveLyapunov(const MatrixXd& A, const MatrixXd& C, MatrixXd* X) {
  const int n = static_cast<int>(A.rows());
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd L(n * n, n * n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      // Block (i, j) of I (x) A' is delta_ij A'; of A' (x) I it is A'(i, j) I = A(j, i) I.
      L.block(i * n, j * n, n, n) = (i == j ? 1.0 : 0.0) * A.transpose() + A(j, i) * I;
    }
  }
  const Eigen::FullPivLU<MatrixXd> lu(L);
  if (!lu.isInvertible()) return false;
  const Eigen::VectorXd c = Eigen::Map<const Eigen::VectorXd>(C.data(), n * n);
  const Eigen::VectorXd x = lu.solve(-c);
  *X = Eigen::Map<const MatrixXd>(x.data(), n, n);
  *X = 0.5 * (*X + X->transpose());
  return X->allFinite();
}

double MaxRealEigenvalue(const MatrixXd& M) {
  const Eigen::EigenSolver<MatrixXd> es(M, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().real().maxCoeff();
}

CareResult Fail(CareResult r, const std::string& why) {
  r.ok = false;
  r.message = "SolveCare(): " + why;
  return r;
}

}  // namespace

double CareResidual(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                    const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R,
                    const Eigen::Ref<const MatrixXd>& P) {
  const MatrixXd BtP = B.transpose() * P;
  const MatrixXd res = A.transpose() * P + P * A - BtP.transpose() * R.ldlt().solve(BtP) + Q;
  return res.norm();
}

CareResult SolveCare(const Eigen::Ref<const MatrixXd>& A, const Eigen::Ref<const MatrixXd>& B,
                     const Eigen::Ref<const MatrixXd>& Q, const Eigen::Ref<const MatrixXd>& R) {
  CareResult result;
  const Eigen::Index n = A.rows();
  const Eigen::Index m = B.cols();
  std::ostringstream dims;
  dims << "A " << A.rows() << "x" << A.cols() << ", B " << B.rows() << "x" << B.cols() << ", Q "
       << Q.rows() << "x" << Q.cols() << ", R " << R.rows() << "x" << R.cols();
  if (n == 0 || A.cols() != n || B.rows() != n || m == 0 || Q.rows() != n || Q.cols() != n ||
      R.rows() != m || R.cols() != m) {
    return Fail(result, "dimension mismatch (" + dims.str() + "): need A nxn, B nxm, Q nxn, R mxm");
  }
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite()) {
    return Fail(result, "non-finite entry in A, B, Q or R");
  }
  const double sym_tol = 1e-10 * std::max(1.0, std::max(Q.norm(), R.norm()));
  if ((Q - Q.transpose()).norm() > sym_tol || (R - R.transpose()).norm() > sym_tol) {
    return Fail(result, "Q and R must be symmetric");
  }
  const Eigen::LLT<MatrixXd> r_llt(R);
  if (r_llt.info() != Eigen::Success) return Fail(result, "R must be positive definite");
  const Eigen::SelfAdjointEigenSolver<MatrixXd> q_eig(Q, Eigen::EigenvaluesOnly);
  if (q_eig.eigenvalues().minCoeff() < -sym_tol) {
    return Fail(result, "Q must be positive semidefinite");
  }

  // Hamiltonian H = [A, -G; -Q, -A'], G = B R^-1 B'; its stable invariant subspace is
  // range [I; P] with P the stabilising solution.
  const MatrixXd G = B * r_llt.solve(B.transpose());
  const Eigen::Index n2 = 2 * n;
  MatrixXd Z(n2, n2);
  Z << A, -G, -Q, -A.transpose();

  // Sign iteration Z <- (Z / c + c Z^-1) / 2 with determinant scaling c = |det Z|^(1/2n)
  // (Byers 1987), which cuts the iteration count when eigenvalues are far from +-1.
  bool converged = false;
  for (int k = 0; k < kMaxSignIterations; ++k) {
    const Eigen::PartialPivLU<MatrixXd> lu(Z);
    const MatrixXd U = lu.matrixLU();
    double log_abs_det = 0.0;
    for (Eigen::Index i = 0; i < n2; ++i) log_abs_det += std::log(std::abs(U(i, i)));
    if (!std::isfinite(log_abs_det)) {
      return Fail(result,
                  "Hamiltonian has eigenvalues on the imaginary axis (singular sign iterate): "
                  "(A, B) not stabilisable or (Q, A) not detectable");
    }
    const double scale = std::exp(log_abs_det / static_cast<double>(n2));
    const MatrixXd Z_inv = lu.inverse();
    const MatrixXd Z_next = 0.5 * (Z / scale + scale * Z_inv);
    if (!Z_next.allFinite()) return Fail(result, "sign iteration diverged (non-finite iterate)");
    const double change = (Z_next - Z).norm() / std::max(1.0, Z.norm());
    Z = Z_next;
    if (change < kSignTolerance) {
      converged = true;
      break;
    }
  }
  // Near-imaginary-axis eigenvalues make convergence slow; Newton-Kleinman below may still
  // rescue a rough iterate, so non-convergence is only an error if refinement fails too.

  // (W + I) [I; P] = 0  =>  [W12; W22 + I] P = -[W11 + I; W21], least squares.
  const MatrixXd I = MatrixXd::Identity(n, n);
  MatrixXd lhs(n2, n);
  MatrixXd rhs(n2, n);
  lhs << Z.topRightCorner(n, n), Z.bottomRightCorner(n, n) + I;
  rhs << -(Z.topLeftCorner(n, n) + I), -Z.bottomLeftCorner(n, n);
  const Eigen::ColPivHouseholderQR<MatrixXd> qr(lhs);
  if (qr.rank() < n) {
    return Fail(result, "stable invariant subspace is not a graph [I; P] (rank " +
                            std::to_string(qr.rank()) + " < " + std::to_string(n) +
                            "): (A, B) not stabilisable or (Q, A) not detectable");
  }
  MatrixXd P = qr.solve(rhs);
  P = 0.5 * (P + P.transpose());
  if (!P.allFinite()) return Fail(result, "non-finite Riccati solution");

  // Newton-Kleinman: P_{k+1} solves (A - G P_k)' P + P (A - G P_k) = -(Q + P_k G P_k).
  // Quadratically convergent from any stabilising P_k; we keep the best residual.
  double best_residual = CareResidual(A, B, Q, R, P);
  MatrixXd best_P = P;
  for (int k = 0; k < kMaxNewtonIterations; ++k) {
    const MatrixXd Ak = A - G * P;
    if (MaxRealEigenvalue(Ak) >= 0.0) break;
    MatrixXd P_next;
    if (!SolveLyapunov(Ak, Q + P * G * P, &P_next)) break;
    const double residual = CareResidual(A, B, Q, R, P_next);
    if (!(residual < best_residual)) break;
    const double step = (P_next - P).norm() / std::max(1.0, P.norm());
    P = P_next;
    best_residual = residual;
    best_P = P;
    if (step < 1e-15) break;
  }

  result.P = best_P;
  result.K = r_llt.solve(B.transpose() * best_P);
  result.residual = best_residual / std::max(1.0, Q.norm());
  const double max_re = MaxRealEigenvalue(A - B * result.K);
  if (!(max_re < 0.0)) {
    std::ostringstream os;
    os << "closed loop A - BK not Hurwitz (max Re(lambda) = " << max_re
       << "): (A, B) not stabilisable or (Q, A) not detectable";
    return Fail(result, os.str());
  }
  constexpr double kResidualTolerance = 1e-8;
  if (!(result.residual < kResidualTolerance)) {
    std::ostringstream os;
    os << "relative residual " << result.residual << " >= " << kResidualTolerance
       << (converged ? "" : " (sign iteration did not converge)");
    return Fail(result, os.str());
  }
  result.ok = true;
  return result;
}

}  // namespace harrier::model
