#include "harrier/config/model_config.hpp"

#include "harrier/config/config.hpp"

namespace harrier::config {

model::DuctedFanParams FromConfig(const DuctedFan& c) {
  model::DuctedFanParams p;
  if (c.has_mass_kg()) p.mass_kg = c.mass_kg();
  if (c.has_inertia_kg_m2()) p.inertia_kg_m2 = c.inertia_kg_m2();
  if (c.has_r_f_m()) p.r_f_m = c.r_f_m();
  if (c.has_mg_eff_n()) p.mg_eff_n = c.mg_eff_n();
  if (c.has_rho_kg_m3()) p.rho_kg_m3 = c.rho_kg_m3();
  if (c.has_wing_area_m2()) p.wing_area_m2 = c.wing_area_m2();
  if (c.has_chord_m()) p.chord_m = c.chord_m();
  if (c.has_cl_alpha()) p.cl_alpha = c.cl_alpha();
  if (c.has_cd0()) p.cd0 = c.cd0();
  if (c.has_cd_alpha()) p.cd_alpha = c.cd_alpha();
  if (c.has_cm_alpha()) p.cm_alpha = c.cm_alpha();
  if (c.has_gyro_coeff()) p.gyro_coeff = c.gyro_coeff();
  return p;
}

model::Arena FromConfig(const Arena& c) {
  model::Arena a;
  if (c.has_x_min_m()) a.x_min_m = c.x_min_m();
  if (c.has_x_max_m()) a.x_max_m = c.x_max_m();
  if (c.has_z_min_m()) a.z_min_m = c.z_min_m();
  if (c.has_z_max_m()) a.z_max_m = c.z_max_m();
  const std::string bad = a.Validate();
  if (!bad.empty()) throw ConfigError("field 'arena': " + bad);
  return a;
}

}  // namespace harrier::config
