#pragma once
// The paper's minimum-time trajectory generation (sec. 5.2) on the partially flat ducted
// fan: x, z, theta each with 4 intervals, order 6, multiplicity 4 (12 coefficients),
// plus the free final time T: the paper's 37 variables, 21 breakpoints.
//
//   min T  s.t. Phi(Z(t_i)) = 0, F_Xb in [F_Xb^min, F_Xb^max], F_Zb in [F_Zb^min, F_Zb^max]
//   hover at (x0, z0) at t = 0 and at (xf, zf) at t = T (x, z up to the second derivative
//   and theta, theta' eliminated exactly: 20 of the 36 coefficients, 17 variables remain).
// The cost T is the residual sqrt(2 T) (1/2 r^2 = T).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/ntg/solver.hpp"

namespace harrier::examples {

struct MinTimeConfig {
  model::DuctedFanParams params;
  double x0_m = 0.0, z0_m = 0.0;
  double xf_m = 2.0, zf_m = 0.0;
  double horizon_guess_s = 3.0;
  int num_breakpoints = 21;
  model::BSplineSpec spline{6, 4, 4};
  double fxb_min_n = 0.0, fxb_max_n = 9.0;
  double fzb_min_n = -3.0, fzb_max_n = 3.0;  // ASSUMPTION: thrust-vectoring limit
  std::string Validate() const;
};

/// Throws std::invalid_argument on a bad config.
ntg::OcpProblem MakeMinTimeProblem(const MinTimeConfig& config);
/// Cold guess: x, z ramps from start to end, theta at hover.
std::vector<Eigen::VectorXd> MinTimeLinearGuess(const MinTimeConfig& config);

}  // namespace harrier::examples
