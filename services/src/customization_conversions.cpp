#include "harrier/services/customization_conversions.hpp"

#include <vector>

namespace harrier::services {
namespace {

// A sequence of n values or none; false when it has another length.
bool Take(const std::vector<double>& seq, std::size_t n, const char* field, std::vector<double>* out,
          std::string* error) {
  out->clear();
  if (seq.empty()) return true;
  if (seq.size() != n) {
    *error = std::string(field) + ": " + std::to_string(seq.size()) + " values, expected " +
             std::to_string(n) + " or none";
    return false;
  }
  *out = seq;
  return true;
}

bool TakeScalar(const std::vector<double>& seq, const char* field, std::optional<double>* out,
                std::string* error) {
  std::vector<double> v;
  if (!Take(seq, 1, field, &v, error)) return false;
  if (!v.empty()) *out = v[0];
  return true;
}

bool TakeBounds(const std::vector<double>& seq, const char* field,
                std::optional<model::InputBounds>* out, std::string* error) {
  std::vector<double> v;
  if (!Take(seq, 2, field, &v, error)) return false;
  if (!v.empty()) *out = model::InputBounds{v[0], v[1]};
  return true;
}

std::vector<double> Scalar(const std::optional<double>& v) {
  return v ? std::vector<double>{*v} : std::vector<double>{};
}

std::vector<double> Bounds(const std::optional<model::InputBounds>& b) {
  return b ? std::vector<double>{b->min_n, b->max_n} : std::vector<double>{};
}

}  // namespace

bool FromMsg(const msg::Customization& in, model::Customization* out, std::string* error) {
  model::Customization c;
  c.version = in.version();
  std::vector<double> v;
  if (!Take(in.q_diag(), 6, "q_diag", &v, error)) return false;
  if (!v.empty()) c.q_diag = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(v.data());
  if (!Take(in.r_diag(), 2, "r_diag", &v, error)) return false;
  if (!v.empty()) c.r_diag = Eigen::Vector2d(v[0], v[1]);
  if (!TakeScalar(in.clf_gamma(), "clf_gamma", &c.clf_gamma, error) ||
      !TakeScalar(in.horizon_s(), "horizon_s", &c.horizon_s, error) ||
      !TakeScalar(in.mass_kg(), "mass_kg", &c.mass_kg, error) ||
      !TakeScalar(in.inertia_kg_m2(), "inertia_kg_m2", &c.inertia_kg_m2, error) ||
      !TakeScalar(in.mg_eff_n(), "mg_eff_n", &c.mg_eff_n, error) ||
      !TakeBounds(in.fxb_bounds_n(), "fxb_bounds_n", &c.fxb_bounds, error) ||
      !TakeBounds(in.fzb_bounds_n(), "fzb_bounds_n", &c.fzb_bounds, error) ||
      !TakeScalar(in.z_floor_m(), "z_floor_m", &c.z_floor_m, error) ||
      !TakeScalar(in.z_ceiling_m(), "z_ceiling_m", &c.z_ceiling_m, error)) {
    return false;
  }
  for (const msg::KeepOutCircle& k : in.circles()) c.circles.push_back({k.x_m(), k.z_m(), k.radius_m()});
  for (const msg::KeepOutBox& b : in.boxes()) {
    c.boxes.push_back({b.x_min_m(), b.x_max_m(), b.z_min_m(), b.z_max_m()});
  }
  *out = std::move(c);
  return true;
}

std::string FromMsgValidated(const msg::Customization& in, double x_m, double z_m,
                             model::Customization* out) {
  std::string reason;
  if (!FromMsg(in, out, &reason)) return reason;
  return model::Validate(*out, x_m, z_m);
}

bool ToMsg(const model::Customization& c, msg::Customization* out, std::string* error) {
  if (c.circles.size() > model::kMaxRegions || c.boxes.size() > model::kMaxRegions) {
    *error = "more than 16 circles or boxes";
    return false;
  }
  out->version(c.version);
  out->q_diag(c.q_diag ? std::vector<double>(c.q_diag->data(), c.q_diag->data() + 6) : std::vector<double>{});
  out->r_diag(c.r_diag ? std::vector<double>{(*c.r_diag)(0), (*c.r_diag)(1)} : std::vector<double>{});
  out->clf_gamma(Scalar(c.clf_gamma));
  out->horizon_s(Scalar(c.horizon_s));
  out->mass_kg(Scalar(c.mass_kg));
  out->inertia_kg_m2(Scalar(c.inertia_kg_m2));
  out->mg_eff_n(Scalar(c.mg_eff_n));
  out->fxb_bounds_n(Bounds(c.fxb_bounds));
  out->fzb_bounds_n(Bounds(c.fzb_bounds));
  out->z_floor_m(Scalar(c.z_floor_m));
  out->z_ceiling_m(Scalar(c.z_ceiling_m));
  std::vector<msg::KeepOutCircle> circles;
  for (const model::KeepOutCircle& k : c.circles) {
    msg::KeepOutCircle m;
    m.x_m(k.x_m);
    m.z_m(k.z_m);
    m.radius_m(k.radius_m);
    circles.push_back(m);
  }
  out->circles(circles);
  std::vector<msg::KeepOutBox> boxes;
  for (const model::KeepOutBox& b : c.boxes) {
    msg::KeepOutBox m;
    m.x_min_m(b.x_min_m);
    m.x_max_m(b.x_max_m);
    m.z_min_m(b.z_min_m);
    m.z_max_m(b.z_max_m);
    boxes.push_back(m);
  }
  out->boxes(boxes);
  return true;
}

}  // namespace harrier::services
