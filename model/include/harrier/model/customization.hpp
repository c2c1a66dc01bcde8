#pragma once
// Online customization (paper sec. 1 and Fig. 1): while the vehicle flies, the mission
// (cost), the condition (model parameters, actuator limits) and the environment (state
// constraints) change, and the optimization-based controller takes them into account at
// its next solve.
//
// A Customization is the whole set of overrides of one version, not a change from the
// previous version: an absent field means "as configured at start-up", so a process that
// (re)starts with only the newest version has the state in force. Positions are world
// frame, z down: the altitude floor is the largest z allowed, the ceiling the smallest.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "harrier/model/ducted_fan.hpp"

namespace harrier::model {

struct KeepOutCircle {
  double x_m = 0.0;
  double z_m = 0.0;
  double radius_m = 0.0;
};

struct KeepOutBox {
  double x_min_m = 0.0;
  double x_max_m = 0.0;
  double z_min_m = 0.0;
  double z_max_m = 0.0;
};

/// Bounds (min, max) of one input [N].
struct InputBounds {
  double min_n = 0.0;
  double max_n = 0.0;
};

struct Customization {
  uint32_t version = 0;  // increments with every change; 0: nothing customized
  // Mission: cost weights of eq. (21) and the horizon.
  std::optional<Eigen::Matrix<double, 6, 1>> q_diag;
  std::optional<Eigen::Vector2d> r_diag;
  std::optional<double> clf_gamma;
  std::optional<double> horizon_s;
  // Condition: model parameters of eq. (20) and actuator limits (a damaged flap).
  std::optional<double> mass_kg;
  std::optional<double> inertia_kg_m2;
  std::optional<double> mg_eff_n;
  std::optional<InputBounds> fxb_bounds;
  std::optional<InputBounds> fzb_bounds;
  // Environment.
  std::optional<double> z_floor_m;
  std::optional<double> z_ceiling_m;
  std::vector<KeepOutCircle> circles;
  std::vector<KeepOutBox> boxes;

  bool has_regions() const {
    return z_floor_m || z_ceiling_m || !circles.empty() || !boxes.empty();
  }
};

/// Physical ranges a customization is checked against.
inline constexpr double kMinMassKg = 0.1, kMaxMassKg = 100.0;
inline constexpr double kMinInertiaKgM2 = 1e-4, kMaxInertiaKgM2 = 10.0;
inline constexpr double kMinWeightN = 0.01, kMaxWeightN = 1000.0;
inline constexpr double kMaxInputN = 100.0;
inline constexpr double kMinHorizonS = 0.2, kMaxHorizonS = 30.0;
inline constexpr double kMaxWeight = 1e6;  // cost weights and gamma
inline constexpr std::size_t kMaxRegions = 16;  // circles, and boxes

/// Empty when `c` may be applied with the vehicle at (x_m, z_m), else the reason, naming
/// the field ("circles[1]: contains the vehicle (x -0.20, z 0.00) m"). Rules: finite
/// weights, q >= 0, r > 0, gamma >= 0; a horizon in [0.2, 30] s; mass, inertia and weight
/// in their physical ranges; input bounds finite, within +-100 N, min < max; floor below
/// the ceiling (larger z) with the vehicle between them; regions of positive size, at most
/// 16 of each kind, none containing the vehicle. Rules that need the configured values too
/// (the hover thrust inside the F_Xb bounds) are checked where they are applied.
std::string Validate(const Customization& c, double x_m, double z_m);

/// True when `a` and `b` override the condition (model parameters, input bounds) alike: a
/// process whose control law depends only on the condition need not rebuild it.
bool SameCondition(const Customization& a, const Customization& b);

/// The model parameters with the condition overrides of `c` applied.
DuctedFanParams Customized(const DuctedFanParams& params, const Customization& c);

/// Distance [m] from (x, z) to the nearest keep-out region, floor or ceiling: negative
/// inside (how deep), +inf with no region.
double RegionClearance(const Customization& c, double x_m, double z_m);

}  // namespace harrier::model
