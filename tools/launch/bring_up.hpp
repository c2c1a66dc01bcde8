#pragma once
// harrier_launch --deployment FILE (no --host): the whole deployment from the console
// host. Each host's launcher is started over ssh (real machines) or in the host's network
// namespace (a rig); the console then flies the mission as a single-host launch does.
#include <string>
#include <vector>

#include "deployment.hpp"
#include "launch_config.pb.h"

namespace harrier::launch {

struct BringUp {
  config::Launch launch;  // mission, checks and timing from the description; no processes
  std::vector<std::string> host_names;
  std::vector<std::vector<std::string>> commands;  // one host launcher each
  std::string profiles_file;                       // the console's generated profile
  std::vector<deploy::ExpectedEndpoint> expected;
};

/// `via`: "ssh", or "netns:PREFIX" (host NAME runs in namespace PREFIX-NAME, see
/// deploy/rig.sh). `run_dir` holds the generated profiles, one folder per host.
/// Throws config::ConfigError on a bad `via`.
BringUp PlanBringUp(const deploy::Deployment& deployment, const std::string& via,
                    const std::string& run_dir);

/// In netns mode, the console must itself run in the console host's namespace: if this
/// process does not, it re-executes itself there (never returns then).
void EnterConsoleNamespace(const deploy::Deployment& deployment, const std::string& via,
                           int argc, char** argv);

}  // namespace harrier::launch
