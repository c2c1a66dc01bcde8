#include "launch_description.hpp"

#include <google/protobuf/util/message_differencer.h>

#include <filesystem>
#include <set>
#include <sstream>

#include "estimator_config.pb.h"
#include "harrier/config/config.hpp"
#include "io_bridge_config.pb.h"
#include "planner_config.pb.h"
#include "tracker_config.pb.h"

namespace harrier::launch {
namespace {

namespace fs = std::filesystem;
namespace pb = google::protobuf;
using config::ConfigError;

constexpr int kMaxBaseDepth = 8;

[[noreturn]] void Refuse(const std::string& origin, const std::string& what) {
  throw ConfigError("invalid configuration:\n" + origin + ": " + what + "\n");
}

std::string AbsoluteIn(const fs::path& dir, const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return (dir / path).lexically_normal().string();
}

// The file's own stack (with `overrides` applied), its paths made absolute against its
// directory.
config::Launch LoadOne(const std::string& path, const std::vector<std::string>& overrides = {}) {
  config::Launch launch = config::LoadConfigOrThrow<config::Launch>(path, overrides);
  const fs::path dir = fs::absolute(path).parent_path();
  if (launch.has_base() && launch.base().empty()) Refuse(path, "field 'base': empty (name a launch file)");
  std::set<std::string> names;
  for (const config::Process& p : launch.process()) {
    // An overlay changes a base's process by naming it once; twice would merge silently.
    if (!names.insert(p.name()).second) Refuse(path, "process name '" + p.name() + "' is used twice");
    if (p.has_config() && p.config().empty()) Refuse(path, "process '" + p.name() + "': field 'config': empty");
    // The launcher passes these itself: a second copy in args would silently win or lose.
    for (const std::string& arg : p.args()) {
      for (const char* own : {"--domain", "--dds-profiles", "--name", "--realtime-priority", "--security"}) {
        if (arg == own || arg.rfind(std::string(own) + "=", 0) == 0) {
          Refuse(path, "process '" + p.name() + "': args pass '" + arg +
                           "', which the launcher sets itself (the launch file's domain, profiles, "
                           "name, priority and security)");
        }
      }
    }
  }
  for (config::Process& p : *launch.mutable_process()) {
    if (p.has_config()) p.set_config(AbsoluteIn(dir, p.config()));
    if (p.executable().find('/') != std::string::npos) {
      p.set_executable(AbsoluteIn(dir, p.executable()));
    }
  }
  if (launch.has_base()) launch.set_base(AbsoluteIn(dir, launch.base()));
  return launch;
}

config::Launch LoadChain(const std::string& path, std::vector<std::string>* chain,
                         const std::vector<std::string>& overrides = {}) {
  const std::string key = fs::weakly_canonical(fs::absolute(path)).string();
  for (const std::string& seen : *chain) {
    if (seen == key) Refuse(chain->front(), "the chain of bases loops at '" + key + "'");
  }
  if (static_cast<int>(chain->size()) >= kMaxBaseDepth) {
    Refuse(chain->front(), "the chain of bases is deeper than " + std::to_string(kMaxBaseDepth));
  }
  chain->push_back(key);
  config::Launch launch = LoadOne(path, overrides);
  if (!launch.has_base()) return launch;
  return Overlay(LoadChain(launch.base(), chain), launch, path);
}

// "modified: horizon_s: 3 -> 2\nadded: ..." as "modified: horizon_s: 3 -> 2; added: ...".
std::string OneLine(std::string report) {
  while (!report.empty() && report.back() == '\n') report.pop_back();
  std::string out;
  std::istringstream lines(report);
  for (std::string line; std::getline(lines, line);) out += (out.empty() ? "" : "; ") + line;
  return out;
}

}  // namespace

std::vector<std::string> ConfigArgs(const config::Process& process) {
  std::vector<std::string> args;
  if (process.has_config()) args.insert(args.end(), {"--config", process.config()});
  for (const std::string& change : process.set()) args.insert(args.end(), {"--set", change});
  return args;
}

std::string ExecutableName(const std::string& executable) {
  std::error_code error;
  const fs::path resolved = executable.find('/') != std::string::npos
                                ? fs::canonical(executable, error)
                                : fs::path(executable);
  return (error ? fs::path(executable) : resolved).filename().string();
}

config::Launch Overlay(const config::Launch& base, const config::Launch& overlay,
                       const std::string& origin) {
  config::Launch out = base;
  out.clear_process();
  for (const std::string& name : overlay.remove_process()) {
    if (FindProcess(base, name) == nullptr) {
      Refuse(origin, "remove_process: the base has no process named '" + name + "'");
    }
  }
  const std::set<std::string> removed(overlay.remove_process().begin(),
                                      overlay.remove_process().end());
  for (const config::Process& p : base.process()) {
    if (removed.count(p.name()) == 0) *out.add_process() = p;
  }
  for (const config::Process& p : overlay.process()) {
    config::Process* same = nullptr;
    for (config::Process& q : *out.mutable_process()) {
      if (q.name() == p.name()) same = &q;
    }
    // MergeFrom: set singular fields replace, repeated ones (args, set) are appended.
    if (same != nullptr) {
      same->MergeFrom(p);
    } else {
      *out.add_process() = p;
    }
  }
  config::Launch rest = overlay;
  rest.clear_process();
  rest.clear_base();
  rest.clear_remove_process();
  out.MergeFrom(rest);
  out.clear_base();
  return out;
}

config::Launch LoadLaunch(const std::string& path, const std::vector<std::string>& overrides) {
  std::vector<std::string> chain;
  config::Launch launch = LoadChain(path, &chain, overrides);
  std::set<std::string> names;
  for (const config::Process& p : launch.process()) {
    if (!names.insert(p.name()).second) Refuse(path, "process name '" + p.name() + "' is used twice");
    if (p.executable().empty()) {
      Refuse(path, "process '" + p.name() + "': field 'executable' is required (no process of "
                   "the base has this name)");
    }
    const std::string exe = ExecutableName(p.executable());
    if (p.has_flight_critical() && !p.flight_critical() &&
        (exe == "io_bridge" || exe == "estimator" || exe == "tracker")) {
      Refuse(path, "process '" + p.name() + "': flight_critical: false on the control loop's " + exe +
                   " (the vehicle cannot fly on without it)");
    }
  }
  return launch;
}

const config::Process* FindProcess(const config::Launch& launch, const std::string& name) {
  for (const config::Process& p : launch.process()) {
    if (p.name() == name) return &p;
  }
  return nullptr;
}

const pb::Message* ConfigPrototype(const std::string& executable) {
  const std::string name = fs::path(executable).filename().string();
  if (name == "planner") return &config::Planner::default_instance();
  if (name == "tracker") return &config::Tracker::default_instance();
  if (name == "estimator") return &config::Estimator::default_instance();
  if (name == "io_bridge") return &config::IoBridge::default_instance();
  return nullptr;
}

std::unique_ptr<pb::Message> EffectiveConfig(const config::Process& process,
                                             const std::vector<std::string>& extra) {
  const pb::Message* prototype = ConfigPrototype(ExecutableName(process.executable()));
  if (prototype == nullptr || !process.has_config()) return nullptr;
  std::vector<std::string> overrides(process.set().begin(), process.set().end());
  overrides.insert(overrides.end(), extra.begin(), extra.end());
  std::unique_ptr<pb::Message> message(prototype->New());
  config::LoadConfig(process.config(), overrides, message.get());
  return message;
}

void CheckConfigs(const config::Launch& launch) {
  std::string errors;
  const auto check = [&](const config::Process& p, const std::vector<std::string>& extra,
                         const std::string& when) {
    try {
      EffectiveConfig(p, extra);
    } catch (const ConfigError& e) {
      errors += "process '" + p.name() + "'" + when + ": " + e.what();
    }
  };
  for (const config::Process& p : launch.process()) {
    check(p, {}, "");
    for (const config::Fault& f : launch.fault()) {
      if (f.process() == p.name() && f.restart_set_size() > 0) {
        check(p, {f.restart_set().begin(), f.restart_set().end()}, " restarted (fault at " +
              std::to_string(f.at_s()) + " s)");
      }
    }
  }
  if (!errors.empty()) throw ConfigError(errors);
}

std::vector<std::string> Drift(const config::Launch& deployed, const config::Launch& flown) {
  std::vector<std::string> drift;
  for (const config::Process& p : flown.process()) {
    const std::string who = "process '" + p.name() + "'";
    const config::Process* d = FindProcess(deployed, p.name());
    // Under a deployed name, the same binary (a link or a copy under another name is not).
    if (d != nullptr && ConfigPrototype(d->executable()) != nullptr &&
        ExecutableName(d->executable()) != ExecutableName(p.executable())) {
      drift.push_back(who + ": runs '" + p.executable() + "', the deployed stack '" +
                      d->executable() + "'");
      continue;
    }
    // A file given by its path in place of the deployed binary of the bin directory (a
    // wrapper script of the same name may add any option).
    if (d != nullptr && ConfigPrototype(d->executable()) != nullptr &&
        d->executable().find('/') == std::string::npos && p.executable().find('/') != std::string::npos) {
      drift.push_back(who + ": runs the file '" + p.executable() + "' in place of the deployed '" +
                      d->executable() + "' of the bin directory");
      continue;
    }
    if (ConfigPrototype(ExecutableName(p.executable())) == nullptr) continue;
    // A configuration is changed by `set` alone, where Drift can read it.
    for (const std::string& arg : p.args()) {
      if (arg.rfind("--set", 0) == 0 || arg.rfind("--config", 0) == 0) {
        drift.push_back(who + ": passes '" + arg + "' in args (a change of its configuration is a `set`)");
      }
    }
    if (d == nullptr) {
      drift.push_back(who + ": the deployed stack has no process of this name");
      continue;
    }
    const std::vector<std::string> declared(p.set().begin(), p.set().end());
    const std::unique_ptr<pb::Message> expected = EffectiveConfig(*d, declared);
    const std::unique_ptr<pb::Message> actual = EffectiveConfig(p);
    if (expected == nullptr || actual == nullptr) {
      if ((expected == nullptr) != (actual == nullptr)) {
        drift.push_back(who + (actual == nullptr ? ": has no config, the deployed one has"
                                                 : ": has a config, the deployed one has none"));
      }
      continue;
    }
    std::string report;
    pb::util::MessageDifferencer differencer;
    differencer.ReportDifferencesToString(&report);
    if (!differencer.Compare(*expected, *actual)) {
      drift.push_back(who + " (" + p.config() + "): differs from the deployed configuration "
                      "in what its set does not declare: " + OneLine(report));
    }
  }
  // The control loop's processes are not optional (a stack without planners is, the tracker
  // flying its hover LQR).
  for (const config::Process& d : deployed.process()) {
    const std::string exe = ExecutableName(d.executable());
    if ((exe == "io_bridge" || exe == "estimator" || exe == "tracker") && FindProcess(flown, d.name()) == nullptr) {
      drift.push_back("process '" + d.name() + "': the deployed stack has it, this one does not");
    }
  }
  return drift;
}

}  // namespace harrier::launch
