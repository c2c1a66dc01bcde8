#include "harrier/estimator/model_customizer.hpp"

#include <exception>

namespace harrier::estimator {

ModelChange ModelCustomizer::Apply(const model::Customization& c, Ekf* ekf) {
  ModelChange out;
  out.version = c.version;
  try {
    const model::DuctedFan customized(model::Customized(configured_, c));  // validates
    ekf->SetModel(customized);
    in_force_ = c;
    out.applied = true;
  } catch (const std::exception& e) {
    out.reason = e.what();
  }
  out.in_force = in_force_.version;
  out.params = ekf->model().params();
  return out;
}

std::optional<ModelChange> ModelCustomizer::OnCustomization(const model::Customization& c,
                                                            const std::string& conversion_error,
                                                            double x_m, double z_m, int64_t now_ns,
                                                            Ekf* ekf, const std::string& source) {
  if (from_planners_) {
    if (!conversion_error.empty()) return std::nullopt;  // the planners refuse it, and say why
    follower_.OnVersion(c, source);
    if (const auto due = follower_.Due(now_ns)) {
      follower_.Settled(due->version);
      return Apply(*due, ekf);
    }
    return std::nullopt;
  }
  ModelChange refused;
  refused.version = c.version;
  refused.in_force = in_force_.version;
  refused.params = ekf->model().params();
  switch (model::CheckVersion(in_force_.version != 0 ? &in_force_ : nullptr, c, &refused.reason)) {
    case model::VersionVerdict::kRepeat:
      return std::nullopt;
    case model::VersionVerdict::kRefused:
      return refused;
    case model::VersionVerdict::kNew:
      break;
  }
  refused.reason = conversion_error.empty() ? model::Validate(c, x_m, z_m) : conversion_error;
  if (!refused.reason.empty()) return refused;
  return Apply(c, ekf);
}

std::optional<ModelChange> ModelCustomizer::OnPlannerStatus(const model::PlannerReport& report,
                                                            Ekf* ekf) {
  if (!from_planners_) return std::nullopt;
  follower_.OnReport(report);
  const auto due = follower_.Due(report.received_ns);
  if (!due) return std::nullopt;
  follower_.Settled(due->version);
  return Apply(*due, ekf);
}

}  // namespace harrier::estimator
