#pragma once
// Shared helpers of the model tests: matrix comparison with a tolerance.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <sstream>

namespace harrier::model::testing {

/// Passes when max |a - b| <= tol, printing both matrices otherwise.
template <typename DerivedA, typename DerivedB>
::testing::AssertionResult MatricesNear(const Eigen::MatrixBase<DerivedA>& a,
                                        const Eigen::MatrixBase<DerivedB>& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "size mismatch";
  }
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << "max |a - b| = " << err << " > " << tol << "\na =\n" << a << "\nb =\n" << b;
  return ::testing::AssertionFailure() << os.str();
}

}  // namespace harrier::model::testing
