#pragma once
// Command line and start-up shared by every Harrier process:
//   <process> --config FILE [--set TEXT]... [--domain N] [--dds-profiles FILE] [--log-level L] [--name ID]
//             [--security DIR [--identity NAME]]
// RunNode() parses it, installs the SIGINT/SIGTERM handlers and maps failures to exit
// codes: 0 clean stop, 1 runtime failure, 2 bad command line or configuration (refused
// before anything is published).
#include <functional>
#include <string>
#include <vector>

#include "harrier/services/dds.hpp"

namespace CLI {
class App;
}

namespace harrier::services {

struct NodeOptions {
  std::string config_path;
  // --set: changes to the file, in protobuf text format, merged in order
  // (config::LoadConfig's overrides; how a launch file's `set` reaches the process).
  std::vector<std::string> config_overrides;
  int domain_id = -1;  // resolved: --domain, else $HARRIER_DOMAIN_ID, else 0
  std::string profiles_file;  // --dds-profiles, else $HARRIER_DDS_PROFILES, else the repo's
  std::string log_level = "info";
  std::string name;  // participant name and header source
  // SCHED_FIFO priority for the process (threads created later, Fast DDS's included,
  // inherit it); 0 keeps the default scheduler. Refused (EPERM): a warning, no failure.
  int realtime_priority = 0;
  // Fault injection (--inject-data-loss): share [%] of outgoing DATA messages dropped.
  int drop_data_percent = 0;
  // DDS Security (--security DIR, else $HARRIER_SECURITY_DIR; empty: plain DDS) and the
  // identity in DIR (--identity, default: the name).
  std::string security_dir;
  std::string identity;
};

enum ExitCode : int { kExitOk = 0, kExitFailure = 1, kExitBadConfig = 2 };

/// Parses the common options (plus any the caller adds in `extend`), resolves the
/// domain and the profiles file, sets up logging and signals, and runs `body`.
/// `config_required`: whether --config must be given.
/// Does not return: it ends the process with body's exit code, after flushing the logs,
/// without static destructors and with the process's DDS participants left to expire
/// (LeaveDomainsWithoutNotice(), dds.hpp). A process's main is `return RunNode(...);`.
[[noreturn]] int RunNode(const std::string& process_name, int argc, char** argv, bool config_required,
            const std::function<void(CLI::App&)>& extend,
            const std::function<int(const NodeOptions&)>& body);

ParticipantOptions MakeParticipantOptions(const NodeOptions& node);

/// Path of the repository's deploy/ directory as built (for defaults).
std::string DefaultDeployDir();

}  // namespace harrier::services
