#pragma once
// Where a mission may send the vehicle: the extent of the stand (or arena) the configuration
// declares. A hover target and a forward flight's altitude outside it are refused by the
// planners and the tracker alike, so that a fat-fingered target (1e9 m, or 22 for 2.2) is not
// chased by a plan or by the tracker's hover fallback. World frame, z down [m].
#include <string>

namespace harrier::model {

struct Arena {
  // Along the stand's track: the paper's maneuvers start 6 m off.
  double x_min_m = -20.0;
  double x_max_m = 20.0;
  // The 2 m stand's vertical travel (io_bridge's z_min_m/z_max_m, +-1 m) less 10 cm.
  double z_min_m = -0.9;
  double z_max_m = 0.9;

  /// Empty when valid (finite, min < max), else "field = value: rule".
  std::string Validate() const;
  /// Empty when (x_m, z_m) lies inside, else the reason naming the extent.
  std::string CheckTarget(double x_m, double z_m) const;
  /// Empty when the altitude z_m lies inside, else the reason.
  std::string CheckAltitude(double z_m) const;
};

}  // namespace harrier::model
