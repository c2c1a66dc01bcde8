#pragma once
// A deployment description (deployment.proto), checked, and what follows from it for one
// host: the Fast DDS profile its participants load, the discovery servers it runs, the
// command line of each of its processes and its systemd units. No DDS here: harrier_deploy
// and the launcher's argument checks use it before anything joins a domain.
#include <cstdint>
#include <string>
#include <vector>

#include "deployment.pb.h"

namespace harrier::deploy {

/// A discovery server as placed: the host it runs on and where clients reach it.
struct ServerPlacement {
  std::string host;
  std::string address;
  uint32_t port = 11811;
  uint32_t id = 0;
  int index = 0;  // in discovery.server

  /// What faults and logs call it: discovery_server_ID.
  std::string Name() const { return "discovery_server_" + std::to_string(id); }
};

/// A restart policy's values, defaults filled in (deployment.proto).
double RestartBackoffS(const config::RestartPolicy& policy);
double RestartMaxBackoffS(const config::RestartPolicy& policy);
uint32_t RestartMaxRestarts(const config::RestartPolicy& policy);

/// A checked description. `dir` resolves its relative paths.
struct Deployment {
  config::Deployment spec;
  std::string path;
  std::string dir;
  std::vector<ServerPlacement> servers;
  std::string security_dir;  // absolute; empty: plain DDS

  const config::Host* FindHost(const std::string& name) const;
  /// Bring-up's vantage point: console_host, else the recorder's host, else the first.
  std::string ConsoleHost() const;
  std::vector<const config::DeployedProcess*> ProcessesOn(const std::string& host) const;
  std::vector<ServerPlacement> ServersOn(const std::string& host) const;
  std::string Resolve(const std::string& relative_path) const;
};

/// Loads and checks `path` (its base stack placed: deployment.proto, field base); throws
/// config::ConfigError with one "file:line:column: field 'path': rule" line per violation.
Deployment LoadDeployment(const std::string& path);

/// Every process's configuration with its sets, and with its restart_set, loaded: a bad
/// change refused before anything starts (launch::CheckConfigs). Throws config::ConfigError.
void CheckConfigs(const Deployment& deployment);

/// The processes the deployment runs as a launch stack (name, executable, config resolved,
/// set, args), for launch::Drift against the deployed stack.
config::Launch StackOf(const Deployment& deployment);

/// Which participant profile a generated file's default is.
enum class ParticipantRole {
  kProcess,   // every Harrier process: a client of the servers in DISCOVERY_SERVER mode
  kObserver,  // the console: a super client (sees every endpoint, for the discovery report)
  kServer,    // a discovery server: the deployment's transports and lease, SERVER
};

/// The name of the participant profile the generated file holds for `role`.
const char* ProfileName(ParticipantRole role);

/// The Fast DDS XML profiles of every participant of the deployment: the QoS file
/// (`qos_profiles`) with discovery set as the description says (UDPv4 only; the initial
/// peers or the server list), a second participant profile for the observer and, in
/// DISCOVERY_SERVER mode, a third for the servers.
/// Throws config::ConfigError if the QoS file cannot be read or has no harrier_participant.
std::string ProfilesXml(const Deployment& deployment);

/// ProfilesXml written to `path` (its folder created); throws std::runtime_error.
void WriteProfiles(const Deployment& deployment, const std::string& path);

/// argv of a discovery server, with the server profile of `profiles_file` (ProfilesXml):
/// the deployment's transports (without it fast-discovery-server takes Fast DDS's default
/// ones, shared memory included, and leaves a 549 kB segment behind when killed).
std::vector<std::string> ServerCommand(const ServerPlacement& server,
                                       const std::string& profiles_file);

/// argv of a process: executable (bare names from `bin_dir`), its config with its sets (and
/// its restart_set when `restarted`), the domain, the profiles and its name.
std::vector<std::string> ProcessCommand(const Deployment& deployment,
                                        const config::DeployedProcess& process,
                                        const std::string& bin_dir,
                                        const std::string& profiles_file, bool restarted);

/// A systemd unit: its file name and text.
struct Unit {
  std::string file_name;
  std::string text;
};

/// One unit per process placed on `host` and one per discovery server there, all bound
/// to harrier-<host>.target; the processes start after the host's servers. Processes load
/// `profiles_file` (FASTRTPS_DEFAULT_PROFILES_FILE and --dds-profiles).
std::vector<Unit> SystemdUnits(const Deployment& deployment, const std::string& host,
                               const std::string& bin_dir, const std::string& profiles_file);

/// An endpoint the running system must have: process `process` writes (or reads) `topic`.
struct ExpectedEndpoint {
  std::string process;
  std::string topic;
  bool writer = false;
};

/// Every endpoint of the deployment's Harrier processes (by executable; other executables
/// add none), for the bring-up's "fully discovered" check.
std::vector<ExpectedEndpoint> ExpectedEndpoints(const Deployment& deployment);

}  // namespace harrier::deploy
