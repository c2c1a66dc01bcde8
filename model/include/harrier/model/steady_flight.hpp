#pragma once
// Operating points of the ducted fan (eq. 20) away from hover, for the forward flight mode
// (paper sec. 5.2): the steady level flight that ends a minimum-time trajectory, and the
// points the tracker's gain schedule linearises at.
#include <string>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::model {

/// Steady level flight at forward velocity v: x'' = z'' = theta'' = 0 with x' = v, z' = 0,
/// theta' = 0, i.e. eq. (20) with the accelerations zero, solved for (theta, F_Xb, F_Zb).
struct SteadyFlight {
  bool ok = false;
  std::string message;  // why not ok
  double theta_rad = 0.0;
  InputVector input = InputVector::Zero();
  StateVector State(double x_m, double z_m, double velocity_mps) const;
};

/// Newton on the three equations, continued from hover (v = 0: theta = pi/2, F_Xb = m g_eff,
/// F_Zb = 0) in steps of at most 0.25 m/s. Never throws.
SteadyFlight SolveSteadyFlight(const DuctedFanParams& params, double velocity_mps);

/// The input that holds x'' = z'' = 0 at state q (the first two rows of eq. 20 solved for
/// (F_Xb, F_Zb): a rotation, always invertible). theta'' is whatever results.
InputVector TranslationalBalanceInput(const DuctedFanParams& params, const StateVector& q);

}  // namespace harrier::model
