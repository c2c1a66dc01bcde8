#include "bring_up.hpp"

#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "harrier/config/config.hpp"

namespace harrier::launch {
namespace {

std::string NetnsPrefix(const std::string& via) {
  if (via == "ssh") return "";
  if (via.rfind("netns:", 0) == 0 && via.size() > 6) return via.substr(6);
  throw config::ConfigError("invalid configuration:\n--via '" + via +
                            "': must be ssh or netns:PREFIX\n");
}

std::string SelfExe() { return std::filesystem::read_symlink("/proc/self/exe").string(); }

}  // namespace

BringUp PlanBringUp(const deploy::Deployment& d, const std::string& via,
                    const std::string& run_dir) {
  const std::string prefix = NetnsPrefix(via);
  BringUp b;
  const config::Deployment& spec = d.spec;
  *b.launch.mutable_mission() = spec.mission();
  if (spec.has_hover_check()) *b.launch.mutable_hover_check() = spec.hover_check();
  *b.launch.mutable_mission_change() = spec.mission_change();
  if (spec.has_duration_s()) b.launch.set_duration_s(spec.duration_s());
  if (spec.has_progress_period_s()) b.launch.set_progress_period_s(spec.progress_period_s());
  b.launch.set_monitor_realtime_priority(spec.console_realtime_priority());
  b.launch.set_startup_timeout_s(spec.has_startup_timeout_s() ? spec.startup_timeout_s() : 60.0);
  const std::string description = std::filesystem::absolute(d.path).string();
  // Hosts with a discovery server first: their clients then find it on their first try.
  std::vector<const config::Host*> hosts;
  for (const config::Host& h : spec.host()) {
    if (!d.ServersOn(h.name()).empty()) hosts.push_back(&h);
  }
  for (const config::Host& h : spec.host()) {
    if (d.ServersOn(h.name()).empty() && !d.ProcessesOn(h.name()).empty()) hosts.push_back(&h);
  }
  for (const config::Host* host : hosts) {
    const config::Host& h = *host;
    std::vector<std::string> argv;
    if (prefix.empty()) {
      argv = {"ssh", "-o", "BatchMode=yes", h.has_ssh() ? h.ssh() : h.address()};
    } else {
      argv = {"ip", "netns", "exec", prefix + "-" + h.name()};
    }
    argv.insert(argv.end(), {SelfExe(), "--deployment", description, "--host", h.name(),
                             "--run-dir", run_dir + "/" + h.name()});
    b.host_names.push_back(h.name());
    b.commands.push_back(argv);
  }
  b.profiles_file = run_dir + "/console/harrier_profiles.xml";
  deploy::WriteProfiles(d, b.profiles_file);
  b.expected = deploy::ExpectedEndpoints(d);
  return b;
}

void EnterConsoleNamespace(const deploy::Deployment& d, const std::string& via, int argc,
                           char** argv) {
  const std::string prefix = NetnsPrefix(via);
  if (prefix.empty()) return;
  const std::string ns = prefix + "-" + d.ConsoleHost();
  struct stat mine {};
  struct stat wanted {};
  if (stat(("/run/netns/" + ns).c_str(), &wanted) != 0) {
    throw config::ConfigError("invalid configuration:\n--via " + via + ": no network namespace '" +
                              ns + "' (deploy/rig.sh up creates it)\n");
  }
  if (stat("/proc/self/ns/net", &mine) == 0 && mine.st_ino == wanted.st_ino &&
      mine.st_dev == wanted.st_dev) {
    return;
  }
  std::vector<std::string> words = {"ip", "netns", "exec", ns, SelfExe()};
  for (int i = 1; i < argc; ++i) words.emplace_back(argv[i]);
  std::vector<char*> args;
  for (std::string& w : words) args.push_back(w.data());
  args.push_back(nullptr);
  spdlog::info("console: entering network namespace {}", ns);
  execvp("ip", args.data());
  throw std::runtime_error("cannot run ip netns exec " + ns);
}

}  // namespace harrier::launch
