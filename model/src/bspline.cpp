#include "harrier/model/bspline.hpp"

#include <algorithm>
#include <cmath>

namespace harrier::model {

std::string BSplineSpec::Validate() const {
  if (order < 2) return "order = " + std::to_string(order) + ": must be >= 2";
  if (intervals < 1) return "intervals = " + std::to_string(intervals) + ": must be >= 1";
  if (multiplicity < 1 || multiplicity > order - 1) {
    return "multiplicity = " + std::to_string(multiplicity) + ": must be in [1, order - 1 = " +
           std::to_string(order - 1) + "]";
  }
  return {};
}

std::vector<double> MakeClampedKnots(const BSplineSpec& spec) {
  std::vector<double> knots;
  knots.reserve(spec.NumCoefficients() + spec.order);
  for (int i = 0; i < spec.order; ++i) knots.push_back(0.0);
  for (int b = 1; b < spec.intervals; ++b) {
    const double s = static_cast<double>(b) / spec.intervals;
    for (int r = 0; r < spec.order - spec.multiplicity; ++r) knots.push_back(s);
  }
  for (int i = 0; i < spec.order; ++i) knots.push_back(1.0);
  return knots;
}

int FindSpan(const std::vector<double>& knots, int order, double s) {
  const int p = static_cast<int>(knots.size()) - order;  // number of coefficients
  const int degree = order - 1;
  if (s >= knots[p]) return p - 1;
  if (s <= knots[degree]) return degree;
  // Last i with knots[i] <= s < knots[i + 1].
  const auto it = std::upper_bound(knots.begin() + degree, knots.begin() + p + 1, s);
  return static_cast<int>(it - knots.begin()) - 1;
}

Eigen::MatrixXd BasisDerivatives(const std::vector<double>& knots, int order, double s,
                                 int max_derivative) {
  const int p = static_cast<int>(knots.size()) - order;
  const int deg = order - 1;
  const int span = FindSpan(knots, order, s);
  const int nd = std::min(max_derivative, deg);
  // The NURBS Book A2.3: ndu holds basis functions (upper triangle) and knot differences.
  Eigen::MatrixXd ndu(order, order);
  Eigen::VectorXd left(order), right(order);
  ndu(0, 0) = 1.0;
  for (int j = 1; j <= deg; ++j) {
    left(j) = s - knots[span + 1 - j];
    right(j) = knots[span + j] - s;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      ndu(j, r) = right(r + 1) + left(j - r);
      const double temp = ndu(r, j - 1) / ndu(j, r);
      ndu(r, j) = saved + right(r + 1) * temp;
      saved = left(j - r) * temp;
    }
    ndu(j, j) = saved;
  }
  Eigen::MatrixXd ders = Eigen::MatrixXd::Zero(nd + 1, order);
  for (int j = 0; j <= deg; ++j) ders(0, j) = ndu(j, deg);
  Eigen::MatrixXd a(2, order);
  for (int r = 0; r <= deg; ++r) {
    int s1 = 0;
    int s2 = 1;
    a(0, 0) = 1.0;
    for (int k = 1; k <= nd; ++k) {
      double d = 0.0;
      const int rk = r - k;
      const int pk = deg - k;
      if (r >= k) {
        a(s2, 0) = a(s1, 0) / ndu(pk + 1, rk);
        d = a(s2, 0) * ndu(rk, pk);
      }
      const int j1 = (rk >= -1) ? 1 : -rk;
      const int j2 = (r - 1 <= pk) ? k - 1 : deg - r;
      for (int j = j1; j <= j2; ++j) {
        a(s2, j) = (a(s1, j) - a(s1, j - 1)) / ndu(pk + 1, rk + j);
        d += a(s2, j) * ndu(rk + j, pk);
      }
      if (r <= pk) {
        a(s2, k) = -a(s1, k - 1) / ndu(pk + 1, r);
        d += a(s2, k) * ndu(r, pk);
      }
      ders(k, r) = d;
      std::swap(s1, s2);
    }
  }
  double factor = deg;
  for (int k = 1; k <= nd; ++k) {
    ders.row(k) *= factor;
    factor *= (deg - k);
  }
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(max_derivative + 1, p);
  out.block(0, span - deg, nd + 1, order) = ders;
  return out;
}

Eigen::VectorXd EvaluateSpline(const std::vector<double>& knots, int order,
                               const Eigen::Ref<const Eigen::VectorXd>& coefficients, double s,
                               int max_derivative) {
  return BasisDerivatives(knots, order, s, max_derivative) * coefficients;
}

}  // namespace harrier::model
