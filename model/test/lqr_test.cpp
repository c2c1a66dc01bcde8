#include "harrier/model/lqr.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "harrier/model/ducted_fan.hpp"
#include "test_util.hpp"

namespace harrier::model {
namespace {

using Eigen::MatrixXd;
using testing::MatricesNear;

TEST(LqrTest, DoubleIntegratorClosedForm) {
  // Given x'' = u, Q = I, R = 1
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const MatrixXd Q = MatrixXd::Identity(2, 2);
  const MatrixXd R = MatrixXd::Identity(1, 1);
  // When solving the CARE
  const CareResult r = SolveCare(A, B, Q, R);
  // Then P = [sqrt3 1; 1 sqrt3] and K = [1 sqrt3]
  ASSERT_TRUE(r.ok) << r.message;
  MatrixXd P(2, 2);
  P << std::sqrt(3.0), 1.0, 1.0, std::sqrt(3.0);
  EXPECT_TRUE(MatricesNear(r.P, P, 1e-12));
  MatrixXd K(1, 2);
  K << 1.0, std::sqrt(3.0);
  EXPECT_TRUE(MatricesNear(r.K, K, 1e-12));
  EXPECT_LT(r.residual, 1e-12);
  EXPECT_LT(CareResidual(A, B, Q, R, r.P), 1e-12);
}

TEST(LqrTest, DuctedFanHoverWithPaperWeights) {
  // Given the ducted fan linearised at hover and the paper's sec. 5.3 weights
  const DuctedFan fan;
  const Linearization lin = fan.Linearize(DuctedFan::HoverState(0, 0), fan.HoverInput());
  Eigen::Matrix<double, 6, 1> q;
  q << 4, 15, 4, 1, 3, 0.3;
  const MatrixXd Q = q.asDiagonal();
  const MatrixXd R = Eigen::Vector2d(0.5, 0.5).asDiagonal();
  // When solving the CARE
  const CareResult r = SolveCare(lin.A, lin.B, Q, R);
  // Then the residual is tiny, P is symmetric positive definite and A - BK is Hurwitz
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_LT(r.residual, 1e-10);
  EXPECT_TRUE(MatricesNear(r.P, r.P.transpose(), 1e-12));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(r.P).eigenvalues().minCoeff(), 0.0);
  const MatrixXd closed = lin.A - lin.B * r.K;
  EXPECT_LT(Eigen::EigenSolver<MatrixXd>(closed).eigenvalues().real().maxCoeff(), -1e-3);
  EXPECT_TRUE(MatricesNear(r.K, R.inverse() * lin.B.transpose() * r.P, 1e-12));
}

TEST(LqrTest, OpenLoopUnstableSystem) {
  // Given a random-ish unstable 4x4 system (matches the Newton-refined fixed point)
  MatrixXd A(4, 4), B(4, 2);
  A << 1, 2, 0, -1, 0, 0.5, 3, 0, -1, 0, 2, 1, 0, 1, 0, -0.5;
  B << 1, 0, 0, 1, 1, 1, 0, 2;
  const MatrixXd Q = MatrixXd::Identity(4, 4);
  const MatrixXd R = MatrixXd::Identity(2, 2) * 0.1;
  const CareResult r = SolveCare(A, B, Q, R);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_LT(r.residual, 1e-10);
  EXPECT_LT(Eigen::EigenSolver<MatrixXd>(A - B * r.K).eigenvalues().real().maxCoeff(), 0.0);
}

TEST(LqrTest, UncontrollableUnstableModeFails) {
  // Given an unstable mode that B cannot reach
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, 2;
  B << 1, 0;
  const CareResult r = SolveCare(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("SolveCare()"), std::string::npos);
  EXPECT_FALSE(r.message.empty());
}

TEST(LqrTest, UncontrollableModeOnImaginaryAxisFails) {
  // Given x1' = x2, x2' = 0 with the input only on x1: the mode at 0 is unreachable
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 1, 0;
  const CareResult r = SolveCare(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty()) << r.message;
}

TEST(LqrTest, RefusesBadDimensionsAndWeights) {
  const MatrixXd A = MatrixXd::Identity(3, 3);
  const MatrixXd B = MatrixXd::Ones(3, 1);
  // Non-square A
  CareResult r =
      SolveCare(MatrixXd::Ones(3, 2), B, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("dimension"), std::string::npos) << r.message;
  // Q of the wrong size
  r = SolveCare(A, B, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
  // R not positive definite
  r = SolveCare(A, B, MatrixXd::Identity(3, 3), -MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("R must be positive definite"), std::string::npos) << r.message;
  // Non-finite entry
  MatrixXd A_nan = A;
  A_nan(0, 0) = std::nan("");
  r = SolveCare(A_nan, B, MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1));
  EXPECT_FALSE(r.ok);
}

}  // namespace
}  // namespace harrier::model
