#include "harrier/model/customization.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace harrier::model {
namespace {

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string Bad(const std::string& field, double value, const std::string& rule) {
  return field + " = " + Num(value) + ": " + rule;
}

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

std::string Where(double x_m, double z_m) {
  std::ostringstream os;
  os.precision(3);
  os << std::fixed << "(x " << x_m << ", z " << z_m << ") m";
  return os.str();
}

std::string CheckBounds(const char* field, const InputBounds& b) {
  const std::string f = field;
  if (!InRange(b.min_n, -kMaxInputN, kMaxInputN)) {
    return Bad(f + ".min_n", b.min_n, "must be finite and within +-100 N");
  }
  if (!InRange(b.max_n, -kMaxInputN, kMaxInputN)) {
    return Bad(f + ".max_n", b.max_n, "must be finite and within +-100 N");
  }
  if (!(b.min_n < b.max_n)) return Bad(f + ".min_n", b.min_n, "must be below max_n = " + Num(b.max_n));
  return {};
}

std::string CheckMission(const Customization& c) {
  if (c.q_diag) {
    for (int i = 0; i < 6; ++i) {
      if (!InRange((*c.q_diag)(i), 0.0, kMaxWeight)) {
        return Bad("q_diag[" + std::to_string(i) + "]", (*c.q_diag)(i), "must be finite and in [0, 1e6]");
      }
    }
  }
  if (c.r_diag) {
    for (int i = 0; i < 2; ++i) {
      const double r = (*c.r_diag)(i);
      if (!InRange(r, 0.0, kMaxWeight) || r == 0.0) {
        return Bad("r_diag[" + std::to_string(i) + "]", r, "must be finite and in (0, 1e6]");
      }
    }
  }
  if (c.clf_gamma && !InRange(*c.clf_gamma, 0.0, kMaxWeight)) {
    return Bad("clf_gamma", *c.clf_gamma, "must be finite and in [0, 1e6]");
  }
  if (c.horizon_s && !InRange(*c.horizon_s, kMinHorizonS, kMaxHorizonS)) {
    return Bad("horizon_s", *c.horizon_s, "must be in [0.2, 30] s");
  }
  return {};
}

std::string CheckCondition(const Customization& c) {
  if (c.mass_kg && !InRange(*c.mass_kg, kMinMassKg, kMaxMassKg)) {
    return Bad("mass_kg", *c.mass_kg, "must be in [0.1, 100] kg");
  }
  if (c.inertia_kg_m2 && !InRange(*c.inertia_kg_m2, kMinInertiaKgM2, kMaxInertiaKgM2)) {
    return Bad("inertia_kg_m2", *c.inertia_kg_m2, "must be in [1e-4, 10] kg m^2");
  }
  if (c.mg_eff_n && !InRange(*c.mg_eff_n, kMinWeightN, kMaxWeightN)) {
    return Bad("mg_eff_n", *c.mg_eff_n, "must be in [0.01, 1000] N");
  }
  if (c.fxb_bounds) {
    const std::string e = CheckBounds("fxb_bounds", *c.fxb_bounds);
    if (!e.empty()) return e;
  }
  if (c.fzb_bounds) {
    const std::string e = CheckBounds("fzb_bounds", *c.fzb_bounds);
    if (!e.empty()) return e;
  }
  return {};
}

double BoxDistance(const KeepOutBox& b, double x, double z) {
  const double dx = std::max(b.x_min_m - x, x - b.x_max_m);
  const double dz = std::max(b.z_min_m - z, z - b.z_max_m);
  if (dx <= 0.0 && dz <= 0.0) return std::max(dx, dz);  // inside: minus the depth
  return std::hypot(std::max(dx, 0.0), std::max(dz, 0.0));
}

std::string CheckEnvironment(const Customization& c, double x, double z) {
  if (c.z_floor_m && !std::isfinite(*c.z_floor_m)) return Bad("z_floor_m", *c.z_floor_m, "must be finite");
  if (c.z_ceiling_m && !std::isfinite(*c.z_ceiling_m)) {
    return Bad("z_ceiling_m", *c.z_ceiling_m, "must be finite");
  }
  if (c.z_floor_m && c.z_ceiling_m && !(*c.z_ceiling_m < *c.z_floor_m)) {
    return Bad("z_ceiling_m", *c.z_ceiling_m,
               "must be above the floor (z down: smaller than z_floor_m = " + Num(*c.z_floor_m) + ")");
  }
  if (c.z_floor_m && z > *c.z_floor_m) {
    return Bad("z_floor_m", *c.z_floor_m, "the vehicle " + Where(x, z) + " is below it");
  }
  if (c.z_ceiling_m && z < *c.z_ceiling_m) {
    return Bad("z_ceiling_m", *c.z_ceiling_m, "the vehicle " + Where(x, z) + " is above it");
  }
  if (c.circles.size() > kMaxRegions) return Bad("circles", static_cast<double>(c.circles.size()), "at most 16 regions");
  if (c.boxes.size() > kMaxRegions) return Bad("boxes", static_cast<double>(c.boxes.size()), "at most 16 regions");
  for (std::size_t i = 0; i < c.circles.size(); ++i) {
    const KeepOutCircle& k = c.circles[i];
    const std::string f = "circles[" + std::to_string(i) + "]";
    if (!std::isfinite(k.x_m) || !std::isfinite(k.z_m)) return f + ": centre must be finite";
    if (!(k.radius_m > 0.0) || !std::isfinite(k.radius_m)) {
      return Bad(f + ".radius_m", k.radius_m, "must be finite and > 0");
    }
    if (std::hypot(x - k.x_m, z - k.z_m) <= k.radius_m) return f + ": contains the vehicle " + Where(x, z);
  }
  for (std::size_t i = 0; i < c.boxes.size(); ++i) {
    const KeepOutBox& b = c.boxes[i];
    const std::string f = "boxes[" + std::to_string(i) + "]";
    if (!std::isfinite(b.x_min_m) || !std::isfinite(b.x_max_m) || !std::isfinite(b.z_min_m) ||
        !std::isfinite(b.z_max_m)) {
      return f + ": corners must be finite";
    }
    if (!(b.x_min_m < b.x_max_m)) return Bad(f + ".x_min_m", b.x_min_m, "must be below x_max_m = " + Num(b.x_max_m));
    if (!(b.z_min_m < b.z_max_m)) return Bad(f + ".z_min_m", b.z_min_m, "must be below z_max_m = " + Num(b.z_max_m));
    if (BoxDistance(b, x, z) <= 0.0) return f + ": contains the vehicle " + Where(x, z);
  }
  return {};
}

}  // namespace

std::string Validate(const Customization& c, double x_m, double z_m) {
  std::string e = CheckMission(c);
  if (e.empty()) e = CheckCondition(c);
  if (e.empty()) e = CheckEnvironment(c, x_m, z_m);
  return e;
}

bool SameCondition(const Customization& a, const Customization& b) {
  const auto same_bounds = [](const std::optional<InputBounds>& x, const std::optional<InputBounds>& y) {
    return x.has_value() == y.has_value() && (!x || (x->min_n == y->min_n && x->max_n == y->max_n));
  };
  return a.mass_kg == b.mass_kg && a.inertia_kg_m2 == b.inertia_kg_m2 && a.mg_eff_n == b.mg_eff_n &&
         same_bounds(a.fxb_bounds, b.fxb_bounds) && same_bounds(a.fzb_bounds, b.fzb_bounds);
}

bool SameContent(const Customization& a, const Customization& b) {
  const auto same_circles = [](const std::vector<KeepOutCircle>& x, const std::vector<KeepOutCircle>& y) {
    return std::equal(x.begin(), x.end(), y.begin(), y.end(), [](const KeepOutCircle& p, const KeepOutCircle& q) {
      return p.x_m == q.x_m && p.z_m == q.z_m && p.radius_m == q.radius_m;
    });
  };
  const auto same_boxes = [](const std::vector<KeepOutBox>& x, const std::vector<KeepOutBox>& y) {
    return std::equal(x.begin(), x.end(), y.begin(), y.end(), [](const KeepOutBox& p, const KeepOutBox& q) {
      return p.x_min_m == q.x_min_m && p.x_max_m == q.x_max_m && p.z_min_m == q.z_min_m &&
             p.z_max_m == q.z_max_m;
    });
  };
  return SameCondition(a, b) && a.q_diag == b.q_diag && a.r_diag == b.r_diag &&
         a.clf_gamma == b.clf_gamma && a.horizon_s == b.horizon_s && a.z_floor_m == b.z_floor_m &&
         a.z_ceiling_m == b.z_ceiling_m && same_circles(a.circles, b.circles) &&
         same_boxes(a.boxes, b.boxes);
}

VersionVerdict CheckVersion(const Customization* in_force, const Customization& next,
                            std::string* reason) {
  const uint32_t current = in_force != nullptr ? in_force->version : 0;
  if (next.version == 0) {
    *reason = "version 0 means nothing customized and cannot be sent";
    return VersionVerdict::kRefused;
  }
  if (in_force != nullptr && next.version == current) {
    if (SameContent(*in_force, next)) return VersionVerdict::kRepeat;
    *reason = "version " + std::to_string(next.version) + " is in force with other content";
    return VersionVerdict::kRefused;
  }
  if (next.version < current) {
    *reason = "version " + std::to_string(next.version) + " is below " + std::to_string(current) +
              " in force (versions only increase)";
    return VersionVerdict::kRefused;
  }
  return VersionVerdict::kNew;
}

void VersionFollower::OnVersion(const Customization& c, const std::string& source) {
  std::size_t from_source = 0;
  for (Held& held : held_) {
    if (held.source != source) continue;
    if (held.c.version == c.version) {
      held.c = c;
      return;
    }
    ++from_source;
  }
  held_.push_back({source, c});
  if (from_source + 1 > kHeld) {
    const auto oldest = std::find_if(held_.begin(), held_.end(),
                                     [&](const Held& h) { return h.source == source; });
    held_.erase(oldest);
  }
}

void VersionFollower::OnReport(const PlannerReport& r) {
  for (PlannerReport& known : reports_) {
    if (known.planner == r.planner) {
      known = r;
      return;
    }
  }
  reports_.push_back(r);
}

const PlannerReport* VersionFollower::Owner(int64_t now_ns) const {
  const PlannerReport* owner = nullptr;
  for (const PlannerReport& r : reports_) {
    if (!r.publishing || now_ns - r.received_ns > timeout_ns_) continue;
    if (owner == nullptr || r.strength > owner->strength) owner = &r;
  }
  return owner;
}

uint32_t VersionFollower::owner_version(int64_t now_ns) const {
  const PlannerReport* owner = Owner(now_ns);
  return owner != nullptr ? owner->in_force : 0;
}

std::optional<Customization> VersionFollower::Due(int64_t now_ns) const {
  const PlannerReport* owner = Owner(now_ns);
  if (owner == nullptr || owner->in_force == settled_) return std::nullopt;
  // A planner with nothing in force (restarted, not yet applied the newest): keep ours.
  if (owner->in_force == 0) return std::nullopt;
  const Customization* any = nullptr;
  for (const Held& held : held_) {
    if (held.c.version != owner->in_force) continue;
    if (held.source == owner->planner) return held.c;
    if (any == nullptr) any = &held.c;
  }
  if (any != nullptr) return *any;
  return std::nullopt;
}

DuctedFanParams Customized(const DuctedFanParams& params, const Customization& c) {
  DuctedFanParams p = params;
  if (c.mass_kg) p.mass_kg = *c.mass_kg;
  if (c.inertia_kg_m2) p.inertia_kg_m2 = *c.inertia_kg_m2;
  if (c.mg_eff_n) p.mg_eff_n = *c.mg_eff_n;
  return p;
}

double RegionClearance(const Customization& c, double x_m, double z_m) {
  double d = std::numeric_limits<double>::infinity();
  if (c.z_floor_m) d = std::min(d, *c.z_floor_m - z_m);
  if (c.z_ceiling_m) d = std::min(d, z_m - *c.z_ceiling_m);
  for (const KeepOutCircle& k : c.circles) d = std::min(d, std::hypot(x_m - k.x_m, z_m - k.z_m) - k.radius_m);
  for (const KeepOutBox& b : c.boxes) d = std::min(d, BoxDistance(b, x_m, z_m));
  return d;
}

}  // namespace harrier::model
