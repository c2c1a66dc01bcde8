#pragma once
// Trajectory <-> planner::SplineTrajectory (separate target harrier_trajectory_conversions,
// so that only the planner and the tracker link the planner library).
#include <string>

#include "harrier/model/spline_trajectory.hpp"
#include "harrier/msg/trajectory.h"

namespace harrier::services {

/// Spline part of the message (order, num_outputs, knots, coefficients, horizon). The
/// outputs must share one order and knot vector and fit the IDL bounds; false with
/// `error` otherwise (nothing is written then).
bool ToMsg(const model::SplineTrajectory& trajectory, msg::Trajectory* out, std::string* error);

/// Checks what a reader must not trust blindly (sizes consistent, values finite, knots
/// non-decreasing, horizon positive) and fills `out`; false with `error` otherwise.
bool FromMsg(const msg::Trajectory& in, model::SplineTrajectory* out, std::string* error);

}  // namespace harrier::services
