#include "harrier/model/bspline.hpp"

#include <gtest/gtest.h>

namespace harrier::model {
namespace {

TEST(BSplineTest, CoefficientCountMatchesNtgFormula) {
  // Given the paper's min-time outputs (4 intervals, order 6, multiplicity 4).
  const BSplineSpec spec{6, 4, 4};
  // Then p = l (k - m) + m = 12 and the knot vector has p + k entries.
  EXPECT_EQ(spec.NumCoefficients(), 12);
  EXPECT_EQ(MakeClampedKnots(spec).size(), 18u);
  EXPECT_TRUE(spec.Validate().empty());
  EXPECT_FALSE(BSplineSpec({4, 2, 4}).Validate().empty());
}

TEST(BSplineTest, PartitionOfUnityAndDerivativesMatchFiniteDifferences) {
  const BSplineSpec spec{5, 3, 3};
  const auto knots = MakeClampedKnots(spec);
  Eigen::VectorXd c(spec.NumCoefficients());
  for (int i = 0; i < c.size(); ++i) c(i) = std::sin(1.3 * i) + 0.1 * i * i;
  for (double s : {0.0, 0.1, 0.31, 0.5, 0.77, 1.0}) {
    const Eigen::MatrixXd b = BasisDerivatives(knots, spec.order, s, 3);
    EXPECT_NEAR(b.row(0).sum(), 1.0, 1e-12);
    const double h = 1e-6;
    const double sp = std::min(s + h, 1.0);
    const double sm = std::max(s - h, 0.0);
    for (int d = 0; d < 3; ++d) {
      const double fd = (EvaluateSpline(knots, spec.order, c, sp, 3)(d) -
                         EvaluateSpline(knots, spec.order, c, sm, 3)(d)) / (sp - sm);
      EXPECT_NEAR(EvaluateSpline(knots, spec.order, c, s, 3)(d + 1), fd, 1e-4 * (1 + std::abs(fd)))
          << "s = " << s << " d = " << d;
    }
  }
}

TEST(BSplineTest, ClampedEndDerivativesDependOnlyOnEndCoefficients) {
  const BSplineSpec spec{6, 4, 4};
  const auto knots = MakeClampedKnots(spec);
  const Eigen::MatrixXd b0 = BasisDerivatives(knots, spec.order, 0.0, 3);
  const Eigen::MatrixXd b1 = BasisDerivatives(knots, spec.order, 1.0, 3);
  for (int d = 0; d <= 3; ++d) {
    EXPECT_DOUBLE_EQ(b0.row(d).tail(spec.NumCoefficients() - d - 1).cwiseAbs().sum(), 0.0);
    EXPECT_DOUBLE_EQ(b1.row(d).head(spec.NumCoefficients() - d - 1).cwiseAbs().sum(), 0.0);
    EXPECT_NE(b0(d, d), 0.0);
  }
}

}  // namespace
}  // namespace harrier::model
