#pragma once
// The check a plan passes before it is published: the constraints of HoverMpcConfig hold
// at the breakpoints only (collocation), so the plan is also evaluated on a fine grid and
// refused if, anywhere on it, an input leaves its bounds by more than the tolerance, or the
// position enters a keep-out region or crosses the altitude floor or ceiling (a plan that
// cuts the corner of a region between breakpoints is not published).
#include <string>

#include "harrier/model/spline_trajectory.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::planner {

struct PlanCheckOptions {
  int samples = 301;                 // evaluation points over [0, T], both ends included
  double input_tolerance_n = 0.05;   // an input this far outside its bounds still passes
  double region_tolerance_m = 0.0;   // how far into a region (or past the floor) is allowed
};

struct PlanCheck {
  bool ok = true;
  std::string reason;             // the worst violation, with its time: empty when ok
  double worst_input_excess_n = 0.0;   // max over the grid of the distance outside the bounds
  double min_clearance_m = 0.0;        // min over the grid of model::RegionClearance (inf: none)
};

/// Evaluates `trajectory` (absolute coordinates) against the bounds and environment of
/// `config`. Never throws.
PlanCheck CheckPlan(const HoverMpcConfig& config, const model::SplineTrajectory& trajectory,
                    const PlanCheckOptions& options = {});

}  // namespace harrier::planner
