#pragma once
// B-spline flat outputs as in NTG (paper sec. 4.2, Figure 3):
//
//   z_j(s) = sum_{i=1}^{p_j} B_{i,k_j}(s) C_i^j,   p_j = l_j (k_j - m_j) + m_j
//
// k = order (degree k - 1), l = number of knot intervals, m = number of smoothness
// conditions at each interior knot (continuity of derivatives 0..m-1, so C^{m-1}).
// Knots are clamped (end knots repeated k times) on the normalised time s in [0, 1]
// with uniform interior breakpoints, each repeated k - m times. Physical time is
// t = s T, so d^d z / dt^d = T^-d d^d z / ds^d (this is what makes a free final time a
// single scalar variable, paper sec. 5.2).
//
// Basis values and derivatives: Cox-de Boor recursion with derivatives (Piegl & Tiller,
// The NURBS Book, algorithm A2.3).
#include <Eigen/Core>
#include <string>
#include <vector>

namespace harrier::model {

/// Shape of one output's spline.
struct BSplineSpec {
  int order = 5;         // k
  int intervals = 4;     // l
  int multiplicity = 4;  // m, 1 <= m <= k - 1

  /// p = l (k - m) + m.
  int NumCoefficients() const { return intervals * (order - multiplicity) + multiplicity; }
  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

/// Clamped knot vector on [0, 1] (size p + k).
std::vector<double> MakeClampedKnots(const BSplineSpec& spec);

/// Index of the knot span [knots[i], knots[i+1]) holding s (s = 1 maps to the last span).
int FindSpan(const std::vector<double>& knots, int order, double s);

/// Basis functions and their derivatives at s: row d (0..max_derivative) holds
/// d^d B_i / ds^d for all p coefficients i (dense; zeros outside the span).
Eigen::MatrixXd BasisDerivatives(const std::vector<double>& knots, int order, double s,
                                 int max_derivative);

/// z(s) and its derivatives (row d = d-th derivative) for coefficients c.
Eigen::VectorXd EvaluateSpline(const std::vector<double>& knots, int order,
                               const Eigen::Ref<const Eigen::VectorXd>& coefficients, double s,
                               int max_derivative);

}  // namespace harrier::model
