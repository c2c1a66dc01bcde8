#pragma once
// Launch descriptions (launch_config.proto) as the stack they start: a file and the bases
// it overlays resolved into one stack, the configuration each process runs with, and how a
// flown stack differs from the deployed one. No DDS: the launcher, the campaigns, the
// deployment tools and the tests share it.
#include <google/protobuf/message.h>

#include <memory>
#include <string>
#include <vector>

#include "launch_config.pb.h"

namespace harrier::launch {

/// `overlay` applied to `base` (launch_config.proto, message Launch): processes matched by
/// name (the overlay's set fields replace the base's, its `args` and `set` are appended),
/// new ones added, remove_process ones left out; the launch-level fields merged as
/// protobuf's MergeFrom. The result has no `base` and no remove_process. Throws
/// config::ConfigError (`origin` names the overlay) when remove_process names a process
/// the base does not have.
config::Launch Overlay(const config::Launch& base, const config::Launch& overlay,
                       const std::string& origin);

/// Loads the launch file at `path` and the chain of bases it names into one stack whose
/// relative paths (each process's config, an executable given as a path) are absolute,
/// resolved against the file that names them. Throws config::ConfigError naming the file:
/// one that cannot be read or does not parse, a chain of bases that loops or is deeper
/// than 8, an empty base, a process name used twice (in one file, or in the stack).
/// `overrides` (harrier_launch's --set) change the file at `path` before its base is read.
config::Launch LoadLaunch(const std::string& path, const std::vector<std::string>& overrides = {});

/// The process named `name`, or nullptr.
const config::Process* FindProcess(const config::Launch& launch, const std::string& name);

/// The arguments that give `process` its configuration: --config FILE (when it has one) and
/// --set TEXT for each of its sets, in order.
std::vector<std::string> ConfigArgs(const config::Process& process);

/// The file name an executable runs as: a path's target when it is a link ("/x/plnr" ->
/// the planner it points at), else the name given.
std::string ExecutableName(const std::string& executable);

/// The message type of an executable's configuration ("planner" -> harrier.config.Planner,
/// likewise tracker, estimator, io_bridge; by the file name of a path), or nullptr for one
/// without a protobuf configuration (the console, the recorder).
const google::protobuf::Message* ConfigPrototype(const std::string& executable);

/// The configuration `process` runs with: its file with its `set`, then `extra`, applied
/// (config::LoadConfig); nullptr when ConfigPrototype knows no schema for it or it has no
/// config. Throws config::ConfigError.
std::unique_ptr<google::protobuf::Message> EffectiveConfig(
    const config::Process& process, const std::vector<std::string>& extra = {});

/// Loads the configuration of every process with a schema, with its `set`s, and again with
/// each RESTART fault's restart_set: a bad change is refused before anything starts, not
/// when the process starts (or restarts mid-flight). Throws config::ConfigError with one
/// "process 'NAME': ..." block per process that fails.
void CheckConfigs(const config::Launch& launch);

/// How `flown` departs from `deployed` beyond what it declares: one line for each of its
/// processes with a configuration schema whose configuration differs from that of the
/// deployed process of the same name with the flown process's own `set` applied, naming
/// the fields; also one for such a process the deployed stack has not, runs under a
/// deployed name with another executable (a link resolved), or passes --set or --config in
/// its args. Empty: `flown` changes only what its `set`s say.
std::vector<std::string> Drift(const config::Launch& deployed, const config::Launch& flown);

}  // namespace harrier::launch
