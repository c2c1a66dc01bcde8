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

// One supervised child: its plan, restarts and memory.
struct Supervised {
  HostChild plan;
  Restarts restarts;
  long rss_kb_start = -1;  // resident memory 10 s after the start, and before the stop
  long rss_kb_end = -1;
};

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
void CheckFiles(const deploy::Deployment& d, const std::vector<Supervised>& all) {
  std::string errors;
  for (const Supervised& sv : all) {
    const std::string& exe = sv.plan.command[0];
    const bool found = exe.find('/') == std::string::npos ? OnPath(exe) : access(exe.c_str(), X_OK) == 0;
    const config::DeployedProcess* p = sv.plan.process;
    const std::string who = p != nullptr ? "process '" + p->name() + "'"
                                         : "discovery server " + std::to_string(sv.plan.server.id);
    if (!found) errors += d.path + ": " + who + ": executable '" + exe + "' not found or not executable" +
                          (p == nullptr ? " (Debian package fastdds-tools)" : "") + "\n";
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
        if (all_[i].restarts.Due(now)) Start(i, true);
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
    for (HostChild& planned : PlanHost(d_, options_.host, bin_dir_, profiles_)) {
      Supervised sv;
      sv.restarts = Restarts(planned.restart);
      children_.push_back(planned.child);
      sv.plan = std::move(planned);
      all_.push_back(std::move(sv));
    }
    CheckFiles(d_, all_);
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

  void Start(std::size_t i, bool restart) {
    Supervised& sv = all_[i];
    Child& c = children_[i];
    c.argv = restart ? sv.plan.restart_command : sv.plan.command;
    c.pid = Spawn(c.argv, sv.plan.realtime_priority);
    c.exited = false;
    c.end_expected = false;
    if (c.pid < 0) {
      spdlog::error("{}: fork failed", c.name);
      c.exited = true;
      OnFailure(i, Clock::now());
      return;
    }
    if (!restart) return;
    sv.restarts.OnRestarted();
    const RestartSchedule& schedule = sv.restarts.schedule();
    const auto cfg = std::find(c.argv.begin(), c.argv.end(), "--config");
    spdlog::warn("{} restarted (pid {}), restart {} of {}, after: {}{}", c.name, c.pid,
                 schedule.restarts(), schedule.max_restarts(), sv.restarts.failures().back(),
                 cfg != c.argv.end() ? ", config " + *(cfg + 1) : "");
  }

  void OnFailure(std::size_t i, Clock::time_point now) {
    const Child& c = children_[i];
    const std::string cause = DescribeStatus(c.status);
    const RestartSchedule::Decision d = all_[i].restarts.OnFailure(cause, now);
    if (!d.delay_s) {
      spdlog::error("{} (pid {}) {}: not restarted ({})", c.name, c.pid, cause, d.why_not);
      return;
    }
    spdlog::error("{} (pid {}) {}: restart in {:.2f} s", c.name, c.pid, cause, *d.delay_s);
  }

  int Summarise() const {
    int exit_code = 0;
    config::Json j;
    j["host"] = options_.host;
    j["processes"] = config::Json::array();
    std::printf("\n=== host %s ===\n", options_.host.c_str());
    for (std::size_t i = 0; i < all_.size(); ++i) {
      const Child& c = children_[i];
      const Restarts& r = all_[i].restarts;
      if (!EndedCleanly(r, c.status)) exit_code = 1;
      const bool given_up = r.schedule().given_up();
      std::printf("%-20s %d restarts, %zu failures, last end: %s%s; resident %ld kB at 10 s, "
                  "%ld kB at the end\n",
                  c.name.c_str(), r.schedule().restarts(), r.failures().size(),
                  DescribeStatus(c.status).c_str(), given_up ? " (not restarted)" : "",
                  all_[i].rss_kb_start, all_[i].rss_kb_end);
      j["processes"].push_back({{"name", c.name},
                                {"restarts", r.schedule().restarts()},
                                {"failures", r.failures()},
                                {"given_up", given_up},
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
  std::vector<Child> children_;  // all_'s, in the same order
  std::unique_ptr<services::Participant> clock_participant_;
  std::unique_ptr<ClockResponder> clock_responder_;
};

}  // namespace

RestartPolicySpec SpecOf(const config::RestartPolicy& p) {
  RestartPolicySpec s;
  s.on_failure = p.kind() == config::RestartPolicy::ON_FAILURE;
  s.backoff_s = deploy::RestartBackoffS(p);
  s.max_backoff_s = deploy::RestartMaxBackoffS(p);
  s.max_restarts = deploy::RestartMaxRestarts(p);
  return s;
}

std::vector<HostChild> PlanHost(const deploy::Deployment& d, const std::string& host,
                                const std::string& bin_dir, const std::string& profiles_file) {
  std::vector<HostChild> plan;
  for (const deploy::ServerPlacement& s : d.ServersOn(host)) {
    const config::DiscoveryServer& spec = d.spec.discovery().server(s.index);
    HostChild h;
    h.server = s;
    h.command = h.restart_command = deploy::ServerCommand(s, profiles_file);
    h.realtime_priority = static_cast<int>(spec.realtime_priority());
    h.restart = SpecOf(spec.restart());
    h.child.name = s.Name();
    h.child.stop_after_all = true;  // discovery outlives every client
    plan.push_back(h);
  }
  for (const config::DeployedProcess* p : d.ProcessesOn(host)) {
    HostChild h;
    h.process = p;
    h.command = deploy::ProcessCommand(d, *p, bin_dir, profiles_file, false);
    h.restart_command = deploy::ProcessCommand(d, *p, bin_dir, profiles_file, true);
    h.restart = SpecOf(p->restart());
    h.child.name = p->name();
    h.child.stop_last = p->stop_last();
    plan.push_back(h);
  }
  for (HostChild& h : plan) h.child.exited = true;  // none started yet
  return plan;
}

RestartSchedule::Decision Restarts::OnFailure(const std::string& cause, Clock::time_point now) {
  failures_.push_back(cause);
  restart_at_.reset();
  RestartSchedule::Decision d = schedule_.OnFailure();
  if (d.delay_s) {
    restart_at_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*d.delay_s));
  }
  return d;
}

void Restarts::OnRestarted() {
  restart_at_.reset();
  schedule_.OnRestarted();
}

bool EndedCleanly(const Restarts& restarts, int wait_status) {
  return !restarts.schedule().given_up() && WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 0;
}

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
