#include "bring_up.hpp"

#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>

#include "harrier/config/config.hpp"
#include "harrier/services/node.hpp"
#include "tool_util.hpp"

namespace harrier::launch {

std::string NetnsPrefix(const std::string& via) {
  if (via == "ssh") return "";
  if (via.rfind("netns:", 0) == 0 && via.size() > 6) return via.substr(6);
  throw config::ConfigError("invalid configuration:\n--via '" + via +
                            "': must be ssh or netns:PREFIX\n");
}

namespace {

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
      // -tt: the remote launcher gets SIGHUP (and stops its processes) when the ssh
      // connection closes, however the console ends.
      argv = {"ssh", "-tt", "-o", "BatchMode=yes", h.has_ssh() ? h.ssh() : h.address()};
    } else {
      argv = {"ip", "netns", "exec", prefix + "-" + h.name()};
    }
    argv.insert(argv.end(), {SelfExe(), "--deployment", description, "--host", h.name(),
                             "--run-dir", run_dir + "/" + h.name(), "--summary-json",
                             run_dir + "/" + h.name() + "/host_summary.json"});
    if (!d.security_dir.empty()) argv.insert(argv.end(), {"--security", d.security_dir});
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

namespace {

// The argv of a live process (empty if it is gone).
std::vector<std::string> CmdLine(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/cmdline");
  std::vector<std::string> words;
  std::string word;
  while (std::getline(in, word, '\0')) words.push_back(word);
  return words;
}

// The processes of network namespace `ns` (the rig's hosts share one PID namespace).
std::vector<pid_t> PidsIn(const std::string& ns) {
  struct stat wanted {};
  std::vector<pid_t> pids;
  if (stat(("/run/netns/" + ns).c_str(), &wanted) != 0) return pids;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    struct stat net {};
    if (stat((entry.path() / "ns/net").c_str(), &net) == 0 && net.st_ino == wanted.st_ino &&
        net.st_dev == wanted.st_dev) {
      pids.push_back(static_cast<pid_t>(std::stol(name)));
    }
  }
  return pids;
}

}  // namespace

bool IsLauncherCommand(const std::vector<std::string>& argv) {
  return std::find(argv.begin(), argv.end(), "--deployment") != argv.end();
}

bool IsProcessCommand(const std::vector<std::string>& argv, const std::string& process) {
  if (argv.empty() || IsLauncherCommand(argv)) return false;
  const auto name = std::find(argv.begin(), argv.end(), "--name");
  if (name != argv.end() && name + 1 != argv.end()) return *(name + 1) == process;
  const auto id = std::find(argv.begin(), argv.end(), "-i");
  return argv[0].find("fast-discovery-server") != std::string::npos && id != argv.end() &&
         id + 1 != argv.end() && "discovery_server_" + *(id + 1) == process;
}

std::string HostOf(const deploy::Deployment& d, const std::string& process) {
  for (const config::DeployedProcess& p : d.spec.process()) {
    if (p.name() == process) return p.host();
  }
  for (const deploy::ServerPlacement& s : d.servers) {
    if (s.Name() == process) return s.host;
  }
  return "";
}

FaultInjector::FaultInjector(const deploy::Deployment& deployment, const std::string& via)
    : d_(deployment), prefix_(NetnsPrefix(via)) {}

bool FaultInjector::Inject(const config::DeploymentFault& f) const {
  using K = config::DeploymentFault;
  switch (f.kind()) {
    case K::KILL: return Signal(HostOf(d_, f.process()), f.process(), SIGKILL);
    case K::STOP: return Signal(HostOf(d_, f.process()), f.process(), SIGSTOP);
    case K::CONT: return Signal(HostOf(d_, f.process()), f.process(), SIGCONT);
    case K::FAIL: return Signal(HostOf(d_, f.process()), f.process(), SIGUSR1);
    case K::RECOVER: return Signal(HostOf(d_, f.process()), f.process(), SIGUSR2);
    case K::LINK_DOWN: return Link(f.host(), false);
    case K::LINK_UP: return Link(f.host(), true);
    case K::HOST_CRASH: return CrashHost(f.host());
    case K::DATA_LOSS: return true;  // in the process's command line from the start
  }
  return false;
}

bool FaultInjector::Signal(const std::string& host, const std::string& process, int sig) const {
  if (prefix_.empty()) {
    const int rc = tools::RunAndWait({"ssh", "-o", "BatchMode=yes", d_.FindHost(host)->address(),
                                      "pkill", "-" + std::to_string(sig), "-f", "--",
                                      "--name " + process + "( |$)"},
                                     "");
    if (rc != 0) spdlog::error("fault: ssh pkill of {} on {} failed ({})", process, host, rc);
    return rc == 0;
  }
  int signalled = 0;
  for (const pid_t pid : PidsIn(prefix_ + "-" + host)) {
    if (IsProcessCommand(CmdLine(pid), process) && kill(pid, sig) == 0) ++signalled;
  }
  if (signalled == 0) spdlog::error("fault: no process {} running on host {}", process, host);
  return signalled > 0;
}

bool FaultInjector::CrashHost(const std::string& host) const {
  if (prefix_.empty()) {
    spdlog::error("fault: HOST_CRASH of {} needs --via netns (over ssh, power the host off)", host);
    return false;
  }
  // Every process the host's launcher started, at once; the launcher (the host's init)
  // and the console stay.
  int killed = 0;
  for (const pid_t pid : PidsIn(prefix_ + "-" + host)) {
    const std::vector<std::string> argv = CmdLine(pid);
    if (argv.empty() || IsLauncherCommand(argv) || pid == getpid()) continue;
    if (kill(pid, SIGKILL) == 0) ++killed;
  }
  spdlog::warn("fault: host {} crashed: {} processes SIGKILLed", host, killed);
  return killed > 0;
}

bool FaultInjector::Link(const std::string& host, bool up) const {
  if (prefix_.empty()) {
    spdlog::error("fault: LINK_{} of {} needs --via netns", up ? "UP" : "DOWN", host);
    return false;
  }
  const int rc = tools::RunAndWait(
      {services::DefaultDeployDir() + "/rig.sh", "link", "--prefix", prefix_, host, up ? "up" : "down"},
      "");
  if (rc != 0) spdlog::error("fault: rig.sh link {} {} failed ({})", host, up ? "up" : "down", rc);
  return rc == 0;
}

}  // namespace harrier::launch
