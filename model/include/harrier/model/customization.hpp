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

/// True when `a` and `b` override the same fields with the same values (the version aside).
bool SameContent(const Customization& a, const Customization& b);

/// Versions of a vehicle only increase. `next` against the version in force (`in_force`,
/// nullptr: none yet): kNew when it is above it and may be validated, kRepeat when it is
/// the version in force again with the same content (a repeated delivery: nothing to do),
/// kRefused with the reason otherwise: version 0, a version below the one in force, or the
/// version in force with other content.
enum class VersionVerdict { kNew, kRepeat, kRefused };
VersionVerdict CheckVersion(const Customization* in_force, const Customization& next,
                            std::string* reason);

/// One planner's word on the customization, from its status.
struct PlannerReport {
  std::string planner;
  uint32_t strength = 0;    // its ownership strength
  bool publishing = false;  // its plans go out (warmed up, solving)
  uint32_t in_force = 0;    // the version it has in force
  int64_t received_ns = 0;  // when the status arrived (local clock)
};

/// One decision per version for the whole vehicle: the planners validate a customization
/// with every rule (the configured vehicle, the estimate, a solve), and a process that
/// only adopts one (the estimator, the tracker) puts in force the version that the
/// strongest publishing planner reports in force: the owner of the trajectory topic, whose
/// plans the vehicle flies. A version no planner put in force is never adopted; with no
/// planner publishing (none reported within the timeout) the version in force stays.
/// Not thread-safe: one caller at a time.
class VersionFollower {
 public:
  explicit VersionFollower(double report_timeout_s = 1.0)
      : timeout_ns_(static_cast<int64_t>(1e9 * report_timeout_s)) {}
  /// A version received, its content kept until a planner decides (the newest kHeld per
  /// sender). `source`: the planner that has it in force (customization_in_force), so that
  /// the owner's own content is the one taken should two planners hold different contents
  /// under one number (two consoles that sent it at once).
  void OnVersion(const Customization& c, const std::string& source = "");
  void OnReport(const PlannerReport& r);
  /// The customization to put in force now: the owner's version when it is not the last
  /// one settled and its content is held. The caller settles it (Settled) whether it could
  /// put it in force or not, so that a version is tried once.
  std::optional<Customization> Due(int64_t now_ns) const;
  void Settled(uint32_t version) { settled_ = version; }
  /// The version the owner reports in force (0: no owner), for the log.
  uint32_t owner_version(int64_t now_ns) const;

  static constexpr std::size_t kHeld = 8;

 private:
  const PlannerReport* Owner(int64_t now_ns) const;
  int64_t timeout_ns_;
  struct Held {
    std::string source;
    Customization c;
  };
  std::vector<Held> held_;
  std::vector<PlannerReport> reports_;
  uint32_t settled_ = 0;
};

/// The model parameters with the condition overrides of `c` applied.
DuctedFanParams Customized(const DuctedFanParams& params, const Customization& c);

/// Distance [m] from (x, z) to the nearest keep-out region, floor or ceiling: negative
/// inside (how deep), +inf with no region.
double RegionClearance(const Customization& c, double x_m, double z_m);

}  // namespace harrier::model
