#pragma once
// harrier_launch --deployment FILE --host NAME: starts the part of a deployment placed on
// one host (its discovery servers first, then its processes) with the profile generated
// from the description, restarts what fails as each restart policy says, logs and counts
// every restart with its cause, and stops everything in order on SIGINT/SIGTERM.
#include <string>

#include "deployment.hpp"

namespace harrier::launch {

struct HostOptions {
  std::string host;
  std::string run_dir;       // the generated profile goes here
  double duration_s = 0.0;   // 0: until SIGINT/SIGTERM
  std::string summary_json;  // restarts and exits per process, if given
};

/// Exit: 0 every process ended cleanly on request, 1 one failed and was not (or no longer)
/// restarted, 2 the host's part cannot start (a binary or config missing).
int RunHost(const deploy::Deployment& deployment, const HostOptions& options);

}  // namespace harrier::launch
