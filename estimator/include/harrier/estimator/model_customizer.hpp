#pragma once
// The EKF's model under online customization (paper Fig. 1, the condition): the configured
// ducted fan with the mass, inertia and weight of the version in force. By default a
// version takes effect here only once the owning planner reports it in force
// (model::VersionFollower): the planners check it against every rule (the configured
// actuator, the estimate, a solve), and the vehicle has one version in force. Alone (a
// stack without planners) it validates each version itself, versions only increasing.
#include <cstdint>
#include <optional>
#include <string>

#include "harrier/estimator/ekf.hpp"
#include "harrier/model/customization.hpp"
#include "harrier/model/ducted_fan.hpp"

namespace harrier::estimator {

struct ModelChange {
  bool applied = false;  // false: refused, `reason` says why, the model in force stays
  uint32_t version = 0;
  uint32_t in_force = 0;  // the version in force afterwards
  std::string reason;
  model::DuctedFanParams params;  // the model in force afterwards
};

class ModelCustomizer {
 public:
  ModelCustomizer(const model::DuctedFanParams& configured, bool from_planners)
      : configured_(configured), from_planners_(from_planners) {}

  /// A version received (`conversion_error`: why it could not be converted), with the
  /// vehicle at (x_m, z_m): following the planners, one a planner has in force
  /// (customization_in_force); alone, the operator's. What changed in `ekf`, when something
  /// is to be said.
  std::optional<ModelChange> OnCustomization(const model::Customization& c,
                                             const std::string& conversion_error, double x_m,
                                             double z_m, int64_t now_ns, Ekf* ekf,
                                             const std::string& source = "");
  /// A planner's status: following the planners, the owner's version may take effect.
  std::optional<ModelChange> OnPlannerStatus(const model::PlannerReport& report, Ekf* ekf);

  uint32_t in_force() const { return in_force_.version; }

 private:
  ModelChange Apply(const model::Customization& c, Ekf* ekf);

  model::DuctedFanParams configured_;
  bool from_planners_;
  model::Customization in_force_;
  model::VersionFollower follower_;
};

}  // namespace harrier::estimator
