#include "harrier/model/spline_trajectory.hpp"

#include <algorithm>

#include "harrier/model/bspline.hpp"

namespace harrier::model {

Eigen::VectorXd SplineTrajectory::EvaluateOutput(int output, double t_s,
                                                 int max_derivative) const {
  const SplineOutput& o = outputs[output];
  const double t = std::clamp(t_s, o.knots_s.front(), o.knots_s.back());
  return BasisDerivatives(o.knots_s, o.order, t, max_derivative) * o.coefficients;
}

Eigen::VectorXd SplineTrajectory::EvaluateFlat(double t_s,
                                               const std::vector<int>& max_derivative) const {
  int n = 0;
  for (int d : max_derivative) n += d + 1;
  Eigen::VectorXd z(n);
  int off = 0;
  for (size_t j = 0; j < max_derivative.size(); ++j) {
    z.segment(off, max_derivative[j] + 1) =
        EvaluateOutput(static_cast<int>(j), t_s, max_derivative[j]);
    off += max_derivative[j] + 1;
  }
  return z;
}

}  // namespace harrier::model
