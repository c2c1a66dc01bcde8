#pragma once
// The planner's configuration file (planner_config.proto) as the core's configuration and
// the node's own settings.
#include <cstdint>

#include "harrier/planner/planner_core.hpp"
#include "planner_config.pb.h"

namespace harrier::planner {

struct NodeSettings {
  PlannerCoreConfig core;
  uint32_t vehicle_id = 0;
  uint32_t ownership_strength = 10;
  double max_rate_hz = 100.0;
  double status_rate_hz = 10.0;
  double rejoin_after_silence_s = 1.5;
  double rejoin_after_stall_s = 0.5;
  double failure_backoff_s = 0.05;
  double estimate_period_s = 0.005;
  double keepalive_period_s = 0.02;
};

/// Unset fields keep the defaults above and the core's. Throws config::ConfigError
/// ("field 'name' = value: rule") on a rule that spans what the schema cannot say.
NodeSettings FromConfig(const config::Planner& c);

}  // namespace harrier::planner
