#include "harrier/model/ducted_fan_trajectory.hpp"

#include "harrier/model/ducted_fan_flat.hpp"

namespace harrier::model {

DesiredPoint EvaluateDuctedFanTrajectory(const model::DuctedFanParams& params,
                                         const SplineTrajectory& trajectory, double t_s) {
  const Eigen::VectorXd z = trajectory.EvaluateFlat(t_s, {2, 2, 2});
  DesiredPoint d;
  DuctedFanFromFlat(params, z.data(), d.state.data(), d.input.data(), &d.dynamics_residual_n_m);
  return d;
}

}  // namespace harrier::model
