#pragma once
// A solved trajectory as the tracker sees it: per output a clamped B-spline in physical
// time t in [0, T] (knots [s], order, coefficients). Evaluating it gives z_j^(d)(t);
// the formulation's flat map (e.g. ducted_fan_flat.hpp) turns those into x_d(t), u_d(t).
#include <Eigen/Core>
#include <vector>

namespace harrier::model {

struct SplineOutput {
  int order = 0;
  std::vector<double> knots_s;    // physical time [s], size coefficients + order
  Eigen::VectorXd coefficients;  // output units ([m] or [rad])
};

struct SplineTrajectory {
  double horizon_s = 0.0;  // T: the trajectory is defined on [0, T]
  std::vector<SplineOutput> outputs;

  /// z_j, z_j', ..., z_j^(max_derivative) at t (clamped into [0, T]).
  Eigen::VectorXd EvaluateOutput(int output, double t_s, int max_derivative) const;
  /// All outputs stacked in the NTG flat-vector layout (each with derivatives
  /// 0..max_derivative[j]).
  Eigen::VectorXd EvaluateFlat(double t_s, const std::vector<int>& max_derivative) const;
};

}  // namespace harrier::model
