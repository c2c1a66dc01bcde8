// harrier_launch: starts the processes of a launch file on one domain, prints a progress
// line about once a second (time, position, mode), publishes the mission, stops everything
// cleanly at the end (or on Ctrl-C) and prints a summary with the hover check and the
// per-hop latency. Exit: 0 ok, 1 a process died or start-up failed, 2 bad configuration,
// 3 the hover check failed.
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "harrier/analysis/traces.hpp"
#include "harrier/config/config.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/services/conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "harrier/config/json_file.hpp"
#include "launch_config.pb.h"
#include "launch_description.hpp"
#include "bring_up.hpp"
#include "children.hpp"
#include "clock_probe.hpp"
#include "deployment.hpp"
#include "discovery_watch.hpp"
#include "host_supervisor.hpp"
#include "launch_children.hpp"
#include "monitor.hpp"

namespace harrier::services {
namespace {

using model::kPi;

struct FaultRecord {
  double at_s = 0.0;
  std::string process;
  std::string action;
  int64_t wall_ns = 0;
};

struct Flags {
  double duration_s = -1.0;
  bool keep_flying = false;
  std::string summary_json;
  std::string trace_prefix;  // <prefix>truth.csv, trajectory.csv, command.csv, planner_status.csv
  std::string deployment;    // a deployment description instead of a launch file
  std::string host;          // with deployment: run this host's part only
  std::string via = "ssh";   // with deployment and no host: how to reach the hosts
  std::string run_dir;       // with deployment: where the generated profiles go
};

// The launch file, checked, and what follows from it with the flags: nothing is started
// before every binary and config has been found.
struct LaunchPlan {
  config::Launch launch;
  double duration_s = 12.0;  // 0: until Ctrl-C
  double progress_s = 1.0;
  double startup_timeout_s = 30.0;
  std::vector<std::vector<std::string>> commands;  // one argv per process, in file order
  std::vector<config::Fault> faults;               // by time (file order among equals)
  // A deployment's bring-up: the console's profile, and what full discovery means.
  std::string participant_profile = "harrier_participant";
  std::vector<launch::DiscoveryWatch::Endpoint> expected;
  std::vector<config::DeploymentFault> deployment_faults;  // by time
  std::shared_ptr<const launch::FaultInjector> injector;
};

[[noreturn]] void Refuse(const std::string& config_path, const std::string& what) {
  throw config::ConfigError("invalid configuration:\n" + config_path + ": " + what);
}

// The argv of one process: its executable (bare names from the launcher's own bin/), its
// config with its overrides and the node flags every Harrier process takes. The launch is
// resolved (LoadLaunch): its paths are absolute.
std::vector<std::string> ProcessCommand(const NodeOptions& node, const config::Launch& launch,
                                        const config::Process& p, const std::string& bin_dir) {
  const std::string exe = p.executable().find('/') == std::string::npos
                              ? bin_dir + "/" + p.executable()
                              : p.executable();
  if (access(exe.c_str(), X_OK) != 0) {
    Refuse(node.config_path,
           "process '" + p.name() + "': executable '" + exe + "' not found or not executable");
  }
  std::vector<std::string> argv = {exe};
  if (p.has_config()) {
    if (access(p.config().c_str(), R_OK) != 0) {
      Refuse(node.config_path, "process '" + p.name() + "': config '" + p.config() + "' cannot be read");
    }
    argv.insert(argv.end(), {"--config", p.config()});
  }
  for (const std::string& change : p.set()) argv.insert(argv.end(), {"--set", change});
  argv.insert(argv.end(), {"--domain", std::to_string(node.domain_id), "--dds-profiles",
                           node.profiles_file, "--name", p.name()});
  const uint32_t priority =
      p.realtime_priority() > 0 ? p.realtime_priority() : launch.realtime_priority();
  if (priority > 0) argv.insert(argv.end(), {"--realtime-priority", std::to_string(priority)});
  if (!node.security_dir.empty()) {
    argv.insert(argv.end(), {"--security", std::filesystem::absolute(node.security_dir).string()});
  }
  argv.insert(argv.end(), p.args().begin(), p.args().end());
  return argv;
}

// Every fault names a process of the file and a known action; returns them by time.
std::vector<config::Fault> CheckedFaults(const std::string& config_path,
                                         const config::Launch& launch,
                                         const std::map<std::string, int>& names) {
  static const std::vector<std::string> kActions = {"KILL", "STOP", "CONT",    "TERM",
                                                    "INT",  "FAIL", "RECOVER", "RESTART"};
  for (const auto& f : launch.fault()) {
    if (names.count(f.process()) == 0) {
      Refuse(config_path,
             "fault at " + std::to_string(f.at_s()) + " s: no process named '" + f.process() + "'");
    }
    if (std::find(kActions.begin(), kActions.end(), f.action()) == kActions.end()) {
      Refuse(config_path, "fault action '" + f.action() +
                              "': must be one of KILL STOP CONT TERM INT FAIL RECOVER RESTART");
    }
  }
  std::vector<config::Fault> faults(launch.fault().begin(), launch.fault().end());
  std::stable_sort(
      faults.begin(), faults.end(),
      [](const config::Fault& a, const config::Fault& b) { return a.at_s() < b.at_s(); });
  return faults;
}

LaunchPlan LoadPlan(const NodeOptions& node, const Flags& flags) {
  LaunchPlan plan;
  plan.launch = launch::LoadLaunch(node.config_path, node.config_overrides);
  launch::OrderForStart(&plan.launch);
  const config::Launch& launch = plan.launch;
  if (launch.process_size() == 0) {
    Refuse(node.config_path, "field 'process': at least one process is required");
  }
  if (launch.has_duration_s()) plan.duration_s = launch.duration_s();
  if (flags.duration_s >= 0) plan.duration_s = flags.duration_s;
  if (flags.keep_flying) plan.duration_s = 0.0;
  if (launch.has_progress_period_s()) plan.progress_s = launch.progress_period_s();
  if (launch.has_startup_timeout_s()) plan.startup_timeout_s = launch.startup_timeout_s();
  const std::string bin_dir =
      std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  std::map<std::string, int> names;
  for (const auto& p : launch.process()) {
    if (names[p.name()]++ > 0)
      Refuse(node.config_path, "process name '" + p.name() + "' is used twice");
    plan.commands.push_back(ProcessCommand(node, launch, p, bin_dir));
  }
  plan.faults = CheckedFaults(node.config_path, launch, names);
  launch::CheckConfigs(launch);  // every set and restart_set, before anything starts
  return plan;
}

// The whole deployment from the console: the host launchers are the children.
LaunchPlan BringUpPlan(const deploy::Deployment& d, const Flags& flags,
                       const std::string& run_dir, NodeOptions* node) {
  launch::BringUp b = launch::PlanBringUp(d, flags.via, run_dir);
  LaunchPlan plan;
  plan.launch = b.launch;
  for (std::size_t i = 0; i < b.commands.size(); ++i) {
    config::Process* p = plan.launch.add_process();
    p->set_name("launch_" + b.host_names[i]);
    p->set_executable(b.commands[i][0]);
  }
  plan.commands = b.commands;
  plan.duration_s = plan.launch.has_duration_s() ? plan.launch.duration_s() : 0.0;
  if (flags.duration_s >= 0) plan.duration_s = flags.duration_s;
  if (flags.keep_flying) plan.duration_s = 0.0;
  if (plan.launch.has_progress_period_s()) plan.progress_s = plan.launch.progress_period_s();
  plan.startup_timeout_s = plan.launch.startup_timeout_s();
  plan.participant_profile = deploy::ProfileName(deploy::ParticipantRole::kObserver);
  for (const deploy::ExpectedEndpoint& e : b.expected) plan.expected.emplace_back(e.process, e.topic, e.writer);
  for (const config::DeploymentFault& f : d.spec.fault()) {
    if (f.kind() != config::DeploymentFault::DATA_LOSS) plan.deployment_faults.push_back(f);
  }
  std::stable_sort(plan.deployment_faults.begin(), plan.deployment_faults.end(),
                   [](const auto& a, const auto& b) { return a.at_s() < b.at_s(); });
  plan.injector = std::make_shared<launch::FaultInjector>(d, flags.via);
  node->domain_id = static_cast<int>(d.spec.domain());
  node->profiles_file = b.profiles_file;
  node->name = "console";
  node->security_dir = d.security_dir;  // identity: the launcher's ("launch", or --identity)
  return plan;
}

void RaiseMonitorPriority(const config::Launch& launch) {
  if (launch.monitor_realtime_priority() == 0) return;
  sched_param param{};
  param.sched_priority = static_cast<int>(launch.monitor_realtime_priority());
  // Not SCHED_RESET_ON_FORK: that also resets the threads created later (clone), and the
  // DDS receive threads are the monitor's real work (starved, its readers fell seconds
  // behind and stalled while SCHED_FIFO planners solved). Children get the default
  // scheduler from Spawn.
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    spdlog::warn(
        "monitor SCHED_FIFO priority {} refused ({}): latency figures include the "
        "monitor's own scheduling",
        param.sched_priority, std::strerror(errno));
  }
}

std::vector<launch::Child> StartChildren(const LaunchPlan& plan) {
  std::vector<launch::Child> children;
  for (std::size_t i = 0; i < plan.commands.size(); ++i) {
    launch::Child c = launch::ChildOf(plan.launch.process(static_cast<int>(i)), plan.commands[i]);
    c.pid = launch::Spawn(c.argv);
    c.started_ns = launch::SteadyNs();
    if (c.pid < 0) throw std::runtime_error("fork failed for " + c.name);
    children.push_back(c);
  }
  return children;
}

// The hover check's limits and, as the flight goes on, its verdict (analysis::HoverJudge:
// the campaigns judge their traces with the same rule).
struct HoverCheck {
  bool enabled = false;
  double after_s = 10.0;
  double max_x_err_m = 0.05;
  double max_theta_err_deg = 1.0;
  analysis::HoverJudge judge{max_x_err_m, max_theta_err_deg};

  bool ok() const { return enabled && judge.verdict().pass; }
  double worst_x_err_m() const { return judge.verdict().max_x_error_m; }
  double worst_theta_err_deg() const { return judge.verdict().max_theta_error_deg; }
  int samples() const { return judge.verdict().samples; }
};

HoverCheck HoverCheckFrom(const config::Launch& launch) {
  const auto& c = launch.hover_check();
  HoverCheck check;
  check.enabled = launch.has_hover_check();
  if (c.has_check_after_s()) check.after_s = c.check_after_s();
  if (c.has_max_x_error_m()) check.max_x_err_m = c.max_x_error_m();
  if (c.has_max_theta_error_deg()) check.max_theta_err_deg = c.max_theta_error_deg();
  check.judge = analysis::HoverJudge(check.max_x_err_m, check.max_theta_err_deg);
  return check;
}

// What the supervise loop changes as the flight goes on.
struct Flight {
  msg::Mission mission;  // the newest one published
  int next_change = 0;
  double check_from_s = 0.0;  // the check restarts its clock at each target change
  std::size_t next_fault = 0;
  std::size_t next_deployment_fault = 0;
  std::vector<FaultRecord> fault_log;
  uint64_t last_truth_count = 0;
  bool live = false;
  std::chrono::steady_clock::time_point live_at{};
  int exit_code = kExitOk;
  double discovery_s = -1.0;  // bring-up: when every expected endpoint was first seen
  std::vector<launch::DiscoveryWatch::Endpoint> missing;  // bring-up: not discovered now
  std::vector<std::string> silent;  // bring-up: expected processes not heard for 1 s
  std::vector<std::string> noncritical_exits;  // "name how it ended", the flight going on
};

// The launcher's own participant and endpoints. Owned by pointer so that they can be
// deleted before the children stop (see Run).
struct Watch {
  std::unique_ptr<launch::DiscoveryWatch> discovery;  // outlives the participant
  std::unique_ptr<Participant> participant;
  std::unique_ptr<launch::ClockProber> clocks;  // bring-up: the hosts' clock offsets
  std::unique_ptr<StackMonitor> monitor;
  std::unique_ptr<Writer<msg::MissionPubSubType>> mission_writer;
};

void PublishDueMissionChange(const config::Launch& launch, double t_live,
                             Writer<msg::MissionPubSubType>* writer, Flight* flight) {
  if (flight->next_change >= launch.mission_change_size() ||
      t_live < launch.mission_change(flight->next_change).at_s()) {
    return;
  }
  const auto& change = launch.mission_change(flight->next_change++);
  msg::Mission& mission = flight->mission;
  mission.mission_id(mission.mission_id() + 1);
  mission.target_x_m(change.target_x_m());
  mission.target_z_m(change.target_z_m());
  writer->Publish(mission);
  flight->check_from_s = t_live;
  spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", mission.mission_id(),
               mission.target_x_m(), mission.target_z_m());
}

void InjectFault(const config::Fault& f, double t_live, std::vector<launch::Child>* children) {
  auto it = std::find_if(children->begin(), children->end(),
                         [&](const launch::Child& c) { return c.name == f.process(); });
  if (f.action() == "RESTART") {
    if (!it->exited) {
      spdlog::warn("fault RESTART {}: still running, not restarted", f.process());
      return;
    }
    for (const std::string& change : f.restart_set()) it->argv.insert(it->argv.end(), {"--set", change});
    it->pid = launch::Spawn(it->argv);
    it->started_ns = launch::SteadyNs();
    it->exited = false;
    it->end_expected = false;
    spdlog::warn("fault at {:.3f} s: RESTART {} (pid {})", t_live, f.process(), it->pid);
  } else if (!it->exited) {
    const std::map<std::string, int> kSignals = {
        {"KILL", SIGKILL}, {"STOP", SIGSTOP}, {"CONT", SIGCONT},   {"TERM", SIGTERM},
        {"INT", SIGINT},   {"FAIL", SIGUSR1}, {"RECOVER", SIGUSR2}};
    const int sig = kSignals.at(f.action());
    if (sig == SIGKILL || sig == SIGTERM || sig == SIGINT) it->end_expected = true;
    kill(it->pid, sig);
    spdlog::warn("fault at {:.3f} s: {} -> {} (pid {})", t_live, f.action(), f.process(), it->pid);
  }
}

void InjectDueFaults(const LaunchPlan& plan, double t_live, std::vector<launch::Child>* children,
                     Flight* flight) {
  while (flight->next_deployment_fault < plan.deployment_faults.size() &&
         t_live >= plan.deployment_faults[flight->next_deployment_fault].at_s()) {
    const config::DeploymentFault& f = plan.deployment_faults[flight->next_deployment_fault++];
    const std::string kind = config::DeploymentFault::Kind_Name(f.kind());
    const std::string target = f.has_host() ? f.host() : f.process();
    spdlog::warn("fault at {:.3f} s: {} {}", t_live, kind, target);
    // Stamped once done: cutting a link takes tens of milliseconds (rig.sh), a signal none.
    if (plan.injector->Inject(f)) flight->fault_log.push_back({t_live, target, kind, NowNs()});
  }
  while (flight->next_fault < plan.faults.size() &&
         t_live >= plan.faults[flight->next_fault].at_s()) {
    const config::Fault& f = plan.faults[flight->next_fault++];
    const FaultRecord record{t_live, f.process(), f.action(), NowNs()};
    InjectFault(f, t_live, children);
    flight->fault_log.push_back(record);
  }
}

// Each new truth sample, from check.after_s after the last target was set.
void SampleHoverCheck(const StackMonitor::Snapshot& snap, double t_live, Flight* flight,
                      HoverCheck* check) {
  if (snap.truths == flight->last_truth_count) return;
  flight->last_truth_count = snap.truths;
  if (t_live - flight->check_from_s < check->after_s) return;
  check->judge.Add(snap.truth.state()[0], snap.truth.state()[2], flight->mission.target_x_m());
}

std::string DescribeEndpoints(const std::vector<launch::DiscoveryWatch::Endpoint>& endpoints) {
  std::string out;
  for (const auto& [process, topic, writer] : endpoints) {
    out += (out.empty() ? "" : ", ") + process + (writer ? " writing " : " reading ") + topic;
  }
  return out;
}

// Bring-up: full discovery is every expected endpoint seen at once, reported the first time.
// Bring-up: the expected processes from which no sample arrived for a second (once the
// plant is live: they all publish at 5 Hz or more).
std::vector<std::string> SilentProcesses(const LaunchPlan& plan, const Watch& watch) {
  const auto heard = watch.monitor->LastHeard();
  const int64_t now = NowNs();
  std::set<std::string> processes;
  for (const auto& e : plan.expected) processes.insert(std::get<0>(e));
  std::vector<std::string> silent;
  for (const std::string& process : processes) {
    const auto it = heard.find(process);
    if (it == heard.end() || now - it->second > 1'000'000'000) silent.push_back(process);
  }
  return silent;
}

void TrackDiscovery(const LaunchPlan& plan, const Watch& watch, double elapsed_s, Flight* flight) {
  if (plan.expected.empty()) return;
  if (flight->live) flight->silent = SilentProcesses(plan, watch);
  flight->missing = watch.discovery->Missing(plan.expected);
  if (!flight->missing.empty() || flight->discovery_s >= 0) return;
  flight->discovery_s = elapsed_s;
  spdlog::info("full discovery after {:.2f} s: {} endpoints of {} participants", elapsed_s,
               plan.expected.size(), watch.discovery->Participants().size());
}

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ",") + n;
  return out;
}

// The processes with an endpoint not discovered now ("a, b").
std::string LostProcesses(const std::vector<launch::DiscoveryWatch::Endpoint>& missing) {
  std::set<std::string> names;
  for (const auto& e : missing) names.insert(std::get<0>(e));
  return Join({names.begin(), names.end()});
}

void PrintProgress(const StackMonitor::Snapshot& snap, double t_live, const LaunchPlan& plan,
                   const Flight& flight) {
  if (!snap.have_truth && !plan.expected.empty()) {
    std::printf("[start-up] discovered %zu of %zu endpoints; waiting for %s\n",
                plan.expected.size() - flight.missing.size(), plan.expected.size(),
                flight.missing.empty() ? "the plant" : LostProcesses(flight.missing).c_str());
    std::fflush(stdout);
    return;
  }
  if (!snap.have_truth) return;
  std::string notes;
  if (!flight.missing.empty()) notes += "  lost: " + LostProcesses(flight.missing);
  if (!flight.silent.empty()) notes += "  silent: " + Join(flight.silent);
  std::printf("[t=%6.2f s] x=%+8.4f m  z=%+8.4f m  theta=%7.2f deg  mode=%-10s cmds=%llu%s%s\n",
              t_live, snap.truth.state()[0], snap.truth.state()[1],
              snap.truth.state()[2] * 180.0 / kPi,
              snap.have_command ? ToString(snap.command.mode()) : "none",
              static_cast<unsigned long long>(snap.truth.commands_received()),
              snap.truth.guard() == msg::PLANT_GUARD_HOLD   ? "  HOVER HOLD"
              : snap.truth.guard() == msg::PLANT_GUARD_SAFE ? "  SAFE COMMAND"
                                                            : "",
              notes.c_str());
  std::fflush(stdout);
}

// Until the flight time is over, Ctrl-C, a process dies or the plant never goes live.
void Supervise(const LaunchPlan& plan, const Watch& watch, std::vector<launch::Child>* children,
               HoverCheck* check, Flight* flight) {
  const auto start = std::chrono::steady_clock::now();
  auto next_progress = start;
  while (!ShutdownRequested()) {
    for (const std::size_t i : launch::ReapChildren(children)) {
      const launch::Child& c = (*children)[i];
      if (!c.flight_critical) {
        spdlog::warn("{} (pid {}) {}: not flight-critical, the flight goes on", c.name, c.pid,
                     launch::DescribeStatus(c.status));
        flight->noncritical_exits.push_back(c.name + " " + launch::DescribeStatus(c.status));
        continue;
      }
      spdlog::error("{} (pid {}) {}: stopping the stack", c.name, c.pid,
                    launch::DescribeStatus(c.status));
      flight->exit_code = kExitFailure;
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    const StackMonitor::Snapshot snap = watch.monitor->Get();
    TrackDiscovery(plan, watch, std::chrono::duration<double>(now - start).count(), flight);
    if (!flight->live && snap.have_truth && snap.truth.armed()) {
      flight->live = true;
      flight->live_at = now;
      watch.monitor->ResetLatency();  // start-up transients are not the loop's latency
      spdlog::info("plant live after {:.2f} s of start-up (discovery included)",
                   std::chrono::duration<double>(now - start).count());
    }
    if (!flight->live && now - start > std::chrono::duration<double>(plan.startup_timeout_s)) {
      spdlog::error("no process brought the plant live within {:.0f} s", plan.startup_timeout_s);
      if (!flight->missing.empty()) {
        spdlog::error("not discovered: {} (check the hosts' links and the discovery servers)",
                      DescribeEndpoints(flight->missing));
      }
      flight->exit_code = kExitFailure;
      return;
    }
    const double t_live =
        flight->live ? std::chrono::duration<double>(now - flight->live_at).count() : 0.0;
    if (flight->live) {
      PublishDueMissionChange(plan.launch, t_live, watch.mission_writer.get(), flight);
      InjectDueFaults(plan, t_live, children, flight);
      SampleHoverCheck(snap, t_live, flight, check);
    }
    if (now >= next_progress) {
      next_progress += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(plan.progress_s));
      PrintProgress(snap, t_live, plan, *flight);
    }
    if (flight->live && plan.duration_s > 0 && t_live >= plan.duration_s) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// A process that was asked to stop and did so cleanly ended with 0; the first that did
// not fails a run that had not failed yet. One that is not flight-critical and ended on its
// own during the flight was reported then (noncritical_exits) and does not.
int ShutdownExitCode(const std::vector<launch::Child>& children, int exit_code) {
  for (const launch::Child& c : children) {
    if (c.end_expected || !c.flight_critical) continue;
    if (exit_code == kExitOk && !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0)) {
      spdlog::error("{} {} on shutdown", c.name, launch::DescribeStatus(c.status));
      exit_code = kExitFailure;
    }
  }
  return exit_code;
}

// What the monitor saw, taken before it is deleted.
struct Observed {
  StackMonitor::Snapshot final_snap;
  std::map<std::string, msg::PlannerStatus> planners;
  std::map<std::string, StackMonitor::VersionsSeen> customization_versions;
  std::string latency_report;
  config::Json latency_json;
  double run_s = 0.0;  // flight time after the plant went live
  std::map<std::string, int64_t> last_discovered;  // bring-up: DiscoveryWatch::LastDiscovered
  std::map<std::string, launch::OffsetEstimate> clock_offsets;  // bring-up: host -> offset
  // Per process still running at the end: CPU time [s] and its share of one core [%] since
  // its start (a deployment's are its host launchers).
  std::map<std::string, std::pair<double, double>> cpu;
};


void PrintSummary(const Observed& o, const msg::Mission& mission, const HoverCheck& check) {
  std::printf("\n=== summary ===\n");
  std::printf("flight time          %.2f s after the plant went live\n", o.run_s);
  if (o.final_snap.have_truth) {
    const auto& t = o.final_snap.truth;
    std::printf(
        "final position       x=%+.4f m z=%+.4f m theta=%.3f deg (target x=%+.3f z=%+.3f)\n",
        t.state()[0], t.state()[1], t.state()[2] * 180.0 / kPi, mission.target_x_m(),
        mission.target_z_m());
    std::printf("commands at plant    %llu accepted, %llu refused, longest gap %.2f ms\n",
                static_cast<unsigned long long>(t.commands_received()),
                static_cast<unsigned long long>(t.commands_rejected()),
                1e-6 * static_cast<double>(t.max_command_gap_ns()));
  }
  if (o.final_snap.have_state) {
    const auto& s = o.final_snap.state;
    std::printf("estimator            %llu fused, refused %llu non-finite, %llu gated, %llu stale\n",
                static_cast<unsigned long long>(s.fused()),
                static_cast<unsigned long long>(s.rejected_non_finite()),
                static_cast<unsigned long long>(s.rejected_gate()),
                static_cast<unsigned long long>(s.rejected_stale()));
  }
  for (const auto& [id, st] : o.planners) {
    std::printf("planner %-12s %llu solves (%.1f per s), %llu failures, last solve %.2f ms, %s\n",
                id.c_str(), static_cast<unsigned long long>(st.solves()),
                o.run_s > 0 ? static_cast<double>(st.solves()) / o.run_s : 0.0,
                static_cast<unsigned long long>(st.failures()), 1e3 * st.last_solve_time_s(),
                st.publishing() ? "publishing" : "not publishing");
  }
  if (check.enabled) {
    std::printf(
        "hover check          %s: %.1f s after the last target was set, max |x - x_target| = %.4f "
        "m (< %.3f), "
        "max |theta - 90 deg| = %.3f deg (< %.2f), %llu samples\n",
        check.ok() ? "PASS" : check.samples() == 0 ? "FAIL (no samples in its window)" : "FAIL", check.after_s, check.worst_x_err_m(), check.max_x_err_m,
        check.worst_theta_err_deg(), check.max_theta_err_deg,
        static_cast<unsigned long long>(check.samples()));
  }
  std::printf("latency (loop, after the plant went live):\n%s", o.latency_report.c_str());
  if (!o.cpu.empty()) {
    std::printf("cpu (share of one core since start):");
    for (const auto& [name, c] : o.cpu) std::printf(" %s %.1f %%", name.c_str(), c.second);
    std::printf("\n");
  }
  std::fflush(stdout);
}

// The launcher's exit code: a failure first, then the hover check (3).
int FinalExitCode(int exit_code, const HoverCheck& check) {
  if (exit_code != kExitOk) return exit_code;
  if (check.enabled && !check.ok()) return 3;
  return kExitOk;
}

config::Json SummaryJson(const NodeOptions& node, int64_t trace_epoch_ns, int exit_code,
                        const Observed& o, const HoverCheck& check,
                        const std::vector<FaultRecord>& fault_log) {
  config::Json j;
  j["trace_epoch_ns"] = trace_epoch_ns;
  j["exit_code"] = exit_code;
  j["flight_time_s"] = o.run_s;
  j["domain_id"] = node.domain_id;
  if (o.final_snap.have_truth) {
    const auto& t = o.final_snap.truth;
    j["final_state"] = config::Json::array();
    for (int i = 0; i < 6; ++i) j["final_state"].push_back(t.state()[static_cast<std::size_t>(i)]);
    j["commands_received"] = t.commands_received();
    j["max_command_gap_ms"] = 1e-6 * static_cast<double>(t.max_command_gap_ns());
  }
  j["planners"] = config::Json::object();
  for (const auto& [id, st] : o.planners) {
    j["planners"][id] = {{"solves", st.solves()}, {"failures", st.failures()}};
  }
  // What each process said it had in force: one version for the vehicle.
  j["customization_in_force"] = config::Json::object();
  for (const auto& [source, v] : o.customization_versions) {
    j["customization_in_force"][source] = {{"seen", v.seen}, {"last", v.last}};
  }
  if (check.enabled) {
    j["hover_check"] = {{"pass", check.ok()},
                        {"max_x_error_m", check.worst_x_err_m()},
                        {"max_theta_error_deg", check.worst_theta_err_deg()},
                        {"samples", check.samples()}};
  }
  j["faults"] = config::Json::array();
  for (const FaultRecord& f : fault_log) {
    j["faults"].push_back(
        {{"at_s", f.at_s}, {"process", f.process}, {"action", f.action}, {"wall_ns", f.wall_ns}});
  }
  j["latency"] = o.latency_json;
  j["cpu"] = config::Json::object();
  for (const auto& [name, c] : o.cpu) j["cpu"][name] = {{"cpu_s", c.first}, {"percent", c.second}};
  return j;
}

// What the traces say about the trajectory's owner and the tracker's mode (the analysis
// library, as the campaigns judge theirs): times on the traces' axis [s].
config::Json TraceFacts(const std::string& prefix) {
  const std::vector<analysis::CommandRow> commands = analysis::ReadCommands(prefix + "command.csv");
  config::Json j;
  j["owner_changes"] = config::Json::array();
  for (const analysis::OwnerChange& c : analysis::OwnerChanges(commands)) {
    j["owner_changes"].push_back({{"t_s", c.t_s}, {"from", c.from}, {"to", c.to}});
  }
  j["owner_switches"] = config::Json::array();
  for (const analysis::OwnerSwitch& s :
       analysis::OwnerSwitches(analysis::ReadTrajectories(prefix + "trajectory.csv"))) {
    j["owner_switches"].push_back({{"t_s", s.t_s}, {"from", s.from}, {"to", s.to}, {"gap_ms", s.gap_ms}});
  }
  j["trajectory_mode_exits"] = config::Json::array();
  const int trajectory = static_cast<int>(msg::CONTROL_MODE_TRAJECTORY);
  for (const analysis::ModeExit& e : analysis::ModeExits(commands, trajectory)) {
    j["trajectory_mode_exits"].push_back(
        {{"t_s", e.t_s}, {"to", ToString(static_cast<msg::ControlMode>(e.to))}});
  }
  return j;
}

// Starts the plan's children, flies the mission and reports.
int Fly(const NodeOptions& node, const LaunchPlan& plan, const Flags& flags) {
  RaiseMonitorPriority(plan.launch);
  Watch watch;
  watch.discovery = std::make_unique<launch::DiscoveryWatch>();
  ParticipantOptions participant = MakeParticipantOptions(node);
  participant.participant_profile = plan.participant_profile;
  participant.discovery_listener = watch.discovery.get();
  watch.participant = std::make_unique<Participant>(participant);
  watch.monitor = std::make_unique<StackMonitor>(*watch.participant);
  if (!plan.expected.empty()) watch.clocks = std::make_unique<launch::ClockProber>(*watch.participant);
  watch.mission_writer = std::make_unique<Writer<msg::MissionPubSubType>>(
      *watch.participant, topics::kMission, topics::kMissionWriter);
  Flight flight;
  flight.mission.vehicle_id(plan.launch.mission().vehicle_id());
  flight.mission.mission_id(1);
  flight.mission.target_x_m(plan.launch.mission().target_x_m());
  flight.mission.target_z_m(plan.launch.mission().target_z_m());
  watch.mission_writer->Publish(flight.mission);  // TRANSIENT_LOCAL: late joiners get it too

  spdlog::info("domain {}, {} processes, run {} s after the plant goes live", node.domain_id,
               plan.commands.size(),
               plan.duration_s > 0 ? std::to_string(plan.duration_s) : "until Ctrl-C");
  std::vector<launch::Child> children = StartChildren(plan);
  HoverCheck check = HoverCheckFrom(plan.launch);
  const int64_t trace_epoch_ns = NowNs();
  if (!flags.trace_prefix.empty()) {
    const std::string& p = flags.trace_prefix;
    watch.monitor->StartTrace({p + "truth.csv", p + "trajectory.csv", p + "command.csv",
                               p + "planner_status.csv"},
                              trace_epoch_ns);
  }
  Supervise(plan, watch, &children, &check, &flight);

  Observed observed;
  observed.final_snap = watch.monitor->Get();
  watch.monitor->StopTrace();
  observed.planners = watch.monitor->PlannerStatuses();
  observed.customization_versions = watch.monitor->CustomizationVersions();
  observed.latency_report = watch.monitor->LatencyReport();
  observed.latency_json = watch.monitor->LatencyJson();
  observed.last_discovered = watch.discovery->LastDiscovered();
  if (watch.clocks) observed.clock_offsets = watch.clocks->Offsets();
  for (const launch::Child& c : children) {
    const double cpu_s = c.exited ? -1.0 : launch::CpuSeconds(c.pid);
    const double alive_s = 1e-9 * static_cast<double>(launch::SteadyNs() - c.started_ns);
    if (cpu_s >= 0 && alive_s > 0) observed.cpu[c.name] = {cpu_s, 100.0 * cpu_s / alive_s};
  }
  watch.clocks.reset();
  // Stop watching before the children stop. No Harrier process announces its departure
  // (LeaveDomainsWithoutNotice(), dds.hpp: a Fast DDS 2.9.1 assert can abort a process that
  // handles one), so the children leave by lease expiry, which the launcher would
  // otherwise see as a lost plant and planners.
  watch.monitor.reset();
  watch.mission_writer.reset();
  watch.participant.reset();
  observed.run_s =
      flight.live
          ? std::chrono::duration<double>(std::chrono::steady_clock::now() - flight.live_at).count()
          : 0.0;
  launch::StopChildren(&children);
  flight.exit_code = ShutdownExitCode(children, flight.exit_code);

  PrintSummary(observed, flight.mission, check);
  if (!plan.expected.empty()) {
    std::printf("%s", launch::ClockOffsetsReport(observed.clock_offsets, "console").c_str());
    if (!flight.silent.empty()) {
      std::printf("silent               NOTHING HEARD for over 1 s at the end from: %s (a process "
                  "restarted while no discovery server was left cannot join)\n",
                  Join(flight.silent).c_str());
    }
    if (flight.missing.empty()) {
      std::printf("discovery            all %zu expected endpoints discovered at the end\n",
                  plan.expected.size());
    } else {
      std::printf("discovery            NOT DISCOVERED at the end: %s (a process that started "
                  "after every discovery server was lost cannot join)\n",
                  DescribeEndpoints(flight.missing).c_str());
    }
    std::fflush(stdout);
  }
  const int exit_code = FinalExitCode(flight.exit_code, check);
  if (!flags.summary_json.empty()) {
    config::Json j =
        SummaryJson(node, trace_epoch_ns, exit_code, observed, check, flight.fault_log);
    j["noncritical_exits"] = flight.noncritical_exits;
    if (!flags.trace_prefix.empty()) j["traces"] = TraceFacts(flags.trace_prefix);
    if (!plan.expected.empty()) {
      j["discovery_s"] = flight.discovery_s;
      j["clock_offsets"] = launch::ClockOffsetsJson(observed.clock_offsets);
      j["participants_discovered_ns"] = config::Json::object();
      for (const auto& [name, ns] : observed.last_discovered) j["participants_discovered_ns"][name] = ns;
      j["silent_at_end"] = flight.silent;
      j["not_discovered_at_end"] = config::Json::array();
      for (const auto& e : flight.missing) j["not_discovered_at_end"].push_back(std::get<0>(e));
    }
    config::WriteJsonFile(flags.summary_json, j);
  }
  return exit_code;
}

int Run(const NodeOptions& node, const Flags& flags, int argc, char** argv) {
  if (flags.deployment.empty()) {
    if (node.config_path.empty()) {
      throw config::ConfigError("invalid configuration:\n--config FILE (a launch file) or "
                                "--deployment FILE is required\n");
    }
    return Fly(node, LoadPlan(node, flags), flags);
  }
  deploy::Deployment d = deploy::LoadDeployment(flags.deployment);
  deploy::CheckConfigs(d);  // every set and restart_set, before anything starts
  if (!node.security_dir.empty()) {
    if (d.spec.discovery().mode() == config::Discovery::DISCOVERY_SERVER) {
      throw config::ConfigError("invalid configuration:\n" + flags.deployment +
                                ": --security needs discovery { mode: INITIAL_PEERS } (the "
                                "discovery servers run without DDS Security)\n");
    }
    d.security_dir = std::filesystem::absolute(node.security_dir);
  }
  const std::string run_dir =
      flags.run_dir.empty() ? "/tmp/harrier-" + std::to_string(d.spec.domain()) : flags.run_dir;
  if (!flags.host.empty()) {
    launch::HostOptions host;
    host.host = flags.host;
    host.run_dir = flags.run_dir.empty() ? run_dir + "/" + flags.host : flags.run_dir;
    host.duration_s = std::max(0.0, flags.duration_s);
    host.summary_json = flags.summary_json;
    return launch::RunHost(d, host);
  }
  launch::EnterConsoleNamespace(d, flags.via, argc, argv);
  NodeOptions console = node;
  const LaunchPlan plan = BringUpPlan(d, flags, run_dir, &console);
  return Fly(console, plan, flags);
}

}  // namespace
}  // namespace harrier::services

int main(int argc, char** argv) {
  // A domain of its own per run unless one is given, so that concurrent runs (tests,
  // several users on one network) never see each other's traffic.
  bool domain_given = std::getenv("HARRIER_DOMAIN_ID") != nullptr;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]).rfind("--domain", 0) == 0) domain_given = true;
  }
  if (!domain_given) {
    const std::string id = std::to_string(20 + (getpid() % 200));
    setenv("HARRIER_DOMAIN_ID", id.c_str(), 1);
  }
  harrier::services::Flags flags;
  return harrier::services::RunNode(
      "launch", argc, argv, /*config_required=*/false,
      [&flags](CLI::App& app) {
        app.add_option("--duration", flags.duration_s,
                       "run length after the plant goes live [s] (overrides the file; 0: forever)");
        app.add_flag("--keep-flying", flags.keep_flying, "fly until Ctrl-C");
        app.add_option("--summary-json", flags.summary_json,
                       "also write the summary as JSON (non-finite numbers as null)");
        app.add_option("--trace", flags.trace_prefix,
                       "write every truth sample, owned trajectory, command and planner status to "
                       "PREFIXtruth.csv, PREFIXtrajectory.csv, PREFIXcommand.csv and "
                       "PREFIXplanner_status.csv (times from the launcher's start, "
                       "trace_epoch_ns in the summary, and the owner changes and mode exits "
                       "they show under traces)");
        app.add_option("--deployment", flags.deployment,
                       "a deployment description (tools/launch/deployment.proto) instead of "
                       "--config: with --host, that host's part; without, every host's");
        app.add_option("--host", flags.host, "with --deployment: run this host's part only");
        app.add_option("--via", flags.via,
                       "with --deployment and no --host: reach the hosts by 'ssh' (default) or "
                       "in network namespaces PREFIX-HOST ('netns:PREFIX', deploy/rig.sh)");
        app.add_option("--run-dir", flags.run_dir,
                       "with --deployment: where the generated DDS profiles go "
                       "(default /tmp/harrier-DOMAIN)");
      },
      [&flags, argc, argv](const harrier::services::NodeOptions& node) {
        return harrier::services::Run(node, flags, argc, argv);
      });
}
