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

/// The network namespace prefix of a `via`: "" for ssh, PREFIX for netns:PREFIX. Throws
/// config::ConfigError on anything else.
std::string NetnsPrefix(const std::string& via);

/// The command line of one of the fault injector's targets: Harrier process `process`
/// (its --name), or discovery server discovery_server_ID (fast-discovery-server -i ID).
/// A host launcher (--deployment) is never one, whatever its arguments.
bool IsLauncherCommand(const std::vector<std::string>& argv);
bool IsProcessCommand(const std::vector<std::string>& argv, const std::string& process);
/// The host a process or discovery server is placed on; "" when none is named so.
std::string HostOf(const deploy::Deployment& deployment, const std::string& process);

/// In netns mode, the console must itself run in the console host's namespace: if this
/// process does not, it re-executes itself there (never returns then).
void EnterConsoleNamespace(const deploy::Deployment& deployment, const std::string& via,
                           int argc, char** argv);

/// Carries out a description's faults from the console: signals to a process (found by
/// its --name on its host), a host's crash, a host's link (the rig's switch port, through
/// deploy/rig.sh). DATA_LOSS is the host launchers' (a flag from the start).
class FaultInjector {
 public:
  FaultInjector(const deploy::Deployment& deployment, const std::string& via);
  /// False, with the reason logged, if it could not be carried out.
  bool Inject(const config::DeploymentFault& fault) const;

 private:
  bool Signal(const std::string& host, const std::string& process, int sig) const;
  bool CrashHost(const std::string& host) const;
  bool Link(const std::string& host, bool up) const;

  const deploy::Deployment& d_;
  std::string prefix_;  // netns prefix; empty over ssh
};

}  // namespace harrier::launch
