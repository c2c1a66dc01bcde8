#pragma once
// The tracker's configuration file (tracker_config.proto) as the core's configuration: the
// process and the in-process tests read the deployed files through it.
#include "harrier/tracker/tracker.hpp"
#include "tracker_config.pb.h"

namespace harrier::tracker {

/// Unset fields keep the core's defaults; min_ready_planners >= 0 overrides the file's.
TrackerNodeConfig TrackerNodeConfigFrom(const config::Tracker& config, int min_ready_planners);

}  // namespace harrier::tracker
