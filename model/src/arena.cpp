#include "harrier/model/arena.hpp"

#include <cmath>
#include <sstream>

namespace harrier::model {
namespace {

std::string Extent(const Arena& a) {
  std::ostringstream os;
  os << "the arena's x in [" << a.x_min_m << ", " << a.x_max_m << "] m, z in [" << a.z_min_m << ", "
     << a.z_max_m << "] m";
  return os.str();
}

bool Inside(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

std::string Arena::Validate() const {
  const auto bad = [](const char* field, double v, const char* rule) {
    std::ostringstream os;
    os << field << " = " << v << ": " << rule;
    return os.str();
  };
  if (!std::isfinite(x_min_m) || !std::isfinite(x_max_m) || !(x_min_m < x_max_m)) {
    return bad("x_max_m", x_max_m, "must be finite and > x_min_m");
  }
  if (!std::isfinite(z_min_m) || !std::isfinite(z_max_m) || !(z_min_m < z_max_m)) {
    return bad("z_max_m", z_max_m, "must be finite and > z_min_m");
  }
  return {};
}

std::string Arena::CheckTarget(double x_m, double z_m) const {
  if (Inside(x_m, x_min_m, x_max_m) && Inside(z_m, z_min_m, z_max_m)) return {};
  std::ostringstream os;
  os << "target (" << x_m << ", " << z_m << ") m: outside " << Extent(*this);
  return os.str();
}

std::string Arena::CheckAltitude(double z_m) const {
  if (Inside(z_m, z_min_m, z_max_m)) return {};
  std::ostringstream os;
  os << "altitude z = " << z_m << " m: outside " << Extent(*this);
  return os.str();
}

}  // namespace harrier::model
