#pragma once
// A planned ducted fan trajectory read back at a time: the B-spline outputs (x, z, theta)
// and their derivatives through the flat map of ducted_fan_flat.hpp give x_d(t) and u_d(t),
// the feedforward of the two degree of freedom design (paper sec. 2, Figure 1).
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/spline_trajectory.hpp"
#include "harrier/model/types.hpp"

namespace harrier::model {

/// State and input of a solved trajectory at trajectory time t in [0, T] (clamped), with
/// the residual of the third equation of eq. (20).
struct DesiredPoint {
  StateVector state;
  InputVector input;
  double dynamics_residual_n_m = 0.0;
};
DesiredPoint EvaluateDuctedFanTrajectory(const DuctedFanParams& params,
                                         const SplineTrajectory& trajectory, double t_s);

}  // namespace harrier::model
