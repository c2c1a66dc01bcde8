#pragma once
// A single-host launch's processes as the launcher's children: the order they start in
// and how each one stops and ends (StopGroups gives the stop order). Decided from the
// launch file alone, before anything starts.
#include <string>
#include <vector>

#include "children.hpp"
#include "launch_config.pb.h"

namespace harrier::launch {

/// Puts the start_first processes (a recorder: up before the publishers) before the
/// others, each part in the file's order.
void OrderForStart(config::Launch* launch);

/// The child a process of the launch is (its name, stop group and flight_critical), with
/// its command line; not started.
Child ChildOf(const config::Process& process, const std::vector<std::string>& argv);

}  // namespace harrier::launch
