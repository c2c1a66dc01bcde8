#pragma once
// The van der Pol integrated cost as an autodiff PointFunction. Kept in its own
// translation unit: Ceres Jet instantiations are slow to compile.
#include <memory>

#include "harrier/ntg/ocp.hpp"

namespace harrier::examples {

/// Residuals (x1, x2, u) of the flat vector (z, z', z''): 1/2 |r|^2 = 1/2 (x1^2 + x2^2 + u^2).
std::unique_ptr<ntg::PointFunction> MakeVanDerPolStageCost();

}  // namespace harrier::examples
