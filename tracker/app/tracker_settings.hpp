#pragma once
// The tracker's configuration file (tracker_config.proto) as the core's configuration: the
// process and the in-process tests read the deployed files through it.
#include "harrier/tracker/tracker.hpp"
#include "tracker_config.pb.h"

namespace harrier::tracker {

/// Unset fields keep the core's defaults.
TrackerNodeConfig TrackerNodeConfigFrom(const config::Tracker& config);

}  // namespace harrier::tracker
