#include "host_supervisor.hpp"

#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "children.hpp"
#include "clock_probe.hpp"
#include "restart_schedule.hpp"
#include "harrier/config/config.hpp"
#include "harrier/config/json_file.hpp"
#include "harrier/services/runtime.hpp"

namespace harrier::launch {
namespace {

using Clock = std::chrono::steady_clock;

// One supervised child and its restart bookkeeping.
struct Supervised {
  const config::DeployedProcess* process = nullptr;  // null: a discovery server
  deploy::ServerPlacement server;
  RestartSchedule schedule;
  std::optional<Clock::time_point> restart_at;
  std::vector<std::string> failures;  // each unexpected end, in order
  long rss_kb_start = -1;  // resident memory 10 s after the start, and before the stop
  long rss_kb_end = -1;
};

RestartPolicySpec Spec(const config::RestartPolicy& p) {
  RestartPolicySpec s;
  s.on_failure = p.kind() == config::RestartPolicy::ON_FAILURE;
  s.backoff_s = deploy::RestartBackoffS(p);
  s.max_backoff_s = deploy::RestartMaxBackoffS(p);
  s.max_restarts = deploy::RestartMaxRestarts(p);
  return s;
}

// VmRSS of a live process [kB]; -1 if it is gone.
long ResidentKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

std::string OwnBinDir() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
}

bool OnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (access((dir + "/" + name).c_str(), X_OK) == 0) return true;
  }
  return false;
}

// Every binary and config of the host's part exists here, before anything starts.
void CheckFiles(const deploy::Deployment& d, const std::vector<Supervised>& all,
                const std::vector<std::vector<std::string>>& commands) {
  std::string errors;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const std::string& exe = commands[i][0];
    const bool found = exe.find('/') == std::string::npos ? OnPath(exe) : access(exe.c_str(), X_OK) == 0;
    const std::string who = all[i].process != nullptr ? "process '" + all[i].process->name() + "'"
                                                       : "discovery server " + std::to_string(all[i].server.id);
    if (!found) errors += d.path + ": " + who + ": executable '" + exe + "' not found or not executable" +
                          (all[i].process == nullptr ? " (Debian package fastdds-tools)" : "") + "\n";
    const config::DeployedProcess* p = all[i].process;
    if (p == nullptr) continue;
    const std::string& cfg = p->config();
    if (!cfg.empty() && access(d.Resolve(cfg).c_str(), R_OK) != 0) {
      errors += d.path + ": " + who + ": config '" + d.Resolve(cfg) + "' cannot be read\n";
    }
  }
  if (!errors.empty()) throw config::ConfigError("invalid configuration:\n" + errors);
}

class HostSupervisor {
 public:
  HostSupervisor(const deploy::Deployment& d, const HostOptions& options)
      : d_(d), options_(options), bin_dir_(OwnBinDir()) {}

  int Run() {
    Plan();
    const auto start = Clock::now();
    for (std::size_t i = 0; i < all_.size(); ++i) Start(i, false);
    StartClockResponder();
    spdlog::info("host {}: {} processes and {} discovery servers started (domain {})",
                 options_.host, d_.ProcessesOn(options_.host).size(),
                 d_.ServersOn(options_.host).size(), d_.spec.domain());
    bool rss_sampled = false;
    while (!services::ShutdownRequested()) {
      const auto now = Clock::now();
      if (!rss_sampled && now - start > std::chrono::seconds(10)) {
        rss_sampled = true;
        SampleResident(&Supervised::rss_kb_start);
      }
      for (std::size_t i : ReapChildren(&children_)) OnFailure(i, now);
      for (std::size_t i = 0; i < all_.size(); ++i) {
        if (all_[i].restart_at && now >= *all_[i].restart_at) Start(i, true);
      }
      if (options_.duration_s > 0 &&
          now - start > std::chrono::duration<double>(options_.duration_s)) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    SampleResident(&Supervised::rss_kb_end);
    StopChildren(&children_);
    return Summarise();
  }

 private:
  void Plan() {
    profiles_ = options_.run_dir + "/harrier_profiles.xml";
    deploy::WriteProfiles(d_, profiles_);
    for (const deploy::ServerPlacement& s : d_.ServersOn(options_.host)) {
      Supervised sv;
      sv.server = s;
      sv.schedule = RestartSchedule(Spec(ServerPolicy(s)));
      all_.push_back(sv);
      commands_.push_back(deploy::ServerCommand(s, profiles_));
    }
    for (const config::DeployedProcess* p : d_.ProcessesOn(options_.host)) {
      Supervised sv;
      sv.process = p;
      sv.schedule = RestartSchedule(Spec(p->restart()));
      all_.push_back(sv);
      commands_.push_back(deploy::ProcessCommand(d_, *p, bin_dir_, profiles_, false));
    }
    CheckFiles(d_, all_, commands_);
    for (std::size_t i = 0; i < all_.size(); ++i) {
      Child c;
      c.name = all_[i].process != nullptr ? all_[i].process->name()
                                          : all_[i].server.Name();
      c.stop_last = all_[i].process != nullptr && all_[i].process->stop_last();
      c.stop_after_all = all_[i].process == nullptr;  // discovery outlives every client
      c.exited = true;
      children_.push_back(c);
    }
  }

  const config::DiscoveryServer& ServerSpec(const deploy::ServerPlacement& s) const {
    return d_.spec.discovery().server(s.index);
  }

  void SampleResident(long Supervised::*field) {
    for (std::size_t i = 0; i < all_.size(); ++i) {
      if (!children_[i].exited) all_[i].*field = ResidentKb(children_[i].pid);
    }
  }

  // The host's answer to clock offset round trips (harrier_latency, the console).
  void StartClockResponder() {
    services::ParticipantOptions p;
    p.domain_id = static_cast<int>(d_.spec.domain());
    p.profiles_file = profiles_;
    p.name = "clock_" + options_.host;
    p.security_dir = d_.security_dir;
    clock_participant_ = std::make_unique<services::Participant>(p);
    const double skew_ms = d_.FindHost(options_.host)->clock_skew_injection_ms();
    if (skew_ms != 0.0) spdlog::warn("fault injection: clock answers {:+.3f} ms off", skew_ms);
    clock_responder_ = std::make_unique<ClockResponder>(*clock_participant_, options_.host,
                                                        static_cast<int64_t>(skew_ms * 1e6));
  }

  config::RestartPolicy ServerPolicy(const deploy::ServerPlacement& s) const {
    return ServerSpec(s).restart();
  }
  int ServerPriority(const deploy::ServerPlacement& s) const {
    return static_cast<int>(ServerSpec(s).realtime_priority());
  }

  void Start(std::size_t i, bool restart) {
    Supervised& sv = all_[i];
    Child& c = children_[i];
    c.argv = restart && sv.process != nullptr
                 ? deploy::ProcessCommand(d_, *sv.process, bin_dir_, profiles_, true)
                 : commands_[i];
    c.pid = Spawn(c.argv, sv.process == nullptr ? ServerPriority(sv.server) : 0);
    c.exited = false;
    c.end_expected = false;
    sv.restart_at.reset();
    if (c.pid < 0) {
      spdlog::error("{}: fork failed", c.name);
      c.exited = true;
      OnFailure(i, Clock::now());
      return;
    }
    if (!restart) return;
    sv.schedule.OnRestarted();
    const auto cfg = std::find(c.argv.begin(), c.argv.end(), "--config");
    spdlog::warn("{} restarted (pid {}), restart {} of {}, after: {}{}", c.name, c.pid,
                 sv.schedule.restarts(), sv.schedule.max_restarts(), sv.failures.back(),
                 cfg != c.argv.end() ? ", config " + *(cfg + 1) : "");
  }

  void OnFailure(std::size_t i, Clock::time_point now) {
    Supervised& sv = all_[i];
    const Child& c = children_[i];
    const std::string cause = DescribeStatus(c.status);
    sv.failures.push_back(cause);
    const RestartSchedule::Decision d = sv.schedule.OnFailure();
    if (!d.delay_s) {
      spdlog::error("{} (pid {}) {}: not restarted ({})", c.name, c.pid, cause, d.why_not);
      return;
    }
    spdlog::error("{} (pid {}) {}: restart in {:.2f} s", c.name, c.pid, cause, *d.delay_s);
    sv.restart_at = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*d.delay_s));
  }

  int Summarise() const {
    int exit_code = 0;
    config::Json j;
    j["host"] = options_.host;
    j["processes"] = config::Json::array();
    std::printf("\n=== host %s ===\n", options_.host.c_str());
    for (std::size_t i = 0; i < all_.size(); ++i) {
      const Child& c = children_[i];
      const bool clean = !all_[i].schedule.given_up() && WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
      if (!clean) exit_code = 1;
      std::printf("%-20s %d restarts, %zu failures, last end: %s%s; resident %ld kB at 10 s, "
                  "%ld kB at the end\n",
                  c.name.c_str(), all_[i].schedule.restarts(), all_[i].failures.size(),
                  DescribeStatus(c.status).c_str(), all_[i].schedule.given_up() ? " (not restarted)" : "",
                  all_[i].rss_kb_start, all_[i].rss_kb_end);
      j["processes"].push_back({{"name", c.name},
                                {"restarts", all_[i].schedule.restarts()},
                                {"failures", all_[i].failures},
                                {"given_up", all_[i].schedule.given_up()},
                                {"last_end", DescribeStatus(c.status)},
                                {"rss_kb_start", all_[i].rss_kb_start},
                                {"rss_kb_end", all_[i].rss_kb_end}});
    }
    std::fflush(stdout);
    j["exit_code"] = exit_code;
    if (!options_.summary_json.empty()) config::WriteJsonFile(options_.summary_json, j);
    return exit_code;
  }

  const deploy::Deployment& d_;
  const HostOptions& options_;
  const std::string bin_dir_;
  std::string profiles_;
  std::vector<Supervised> all_;
  std::vector<std::vector<std::string>> commands_;
  std::vector<Child> children_;
  std::unique_ptr<services::Participant> clock_participant_;
  std::unique_ptr<ClockResponder> clock_responder_;
};

}  // namespace

int RunHost(const deploy::Deployment& deployment, const HostOptions& options) {
  if (deployment.FindHost(options.host) == nullptr) {
    throw config::ConfigError("invalid configuration:\n" + deployment.path + ": no host named '" +
                              options.host + "'\n");
  }
  // A hang-up (the bring-up's ssh connection closed) is a stop request too.
  std::signal(SIGHUP, [](int) { services::RequestShutdown(); });
  return HostSupervisor(deployment, options).Run();
}

}  // namespace harrier::launch
