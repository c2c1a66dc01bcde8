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
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "harrier/config/config.hpp"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/services/conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "launch_config.pb.h"
#include "monitor.hpp"

namespace harrier::services {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Child {
  std::string name;
  std::vector<std::string> argv;
  pid_t pid = -1;
  bool exited = false;
  int status = 0;
  bool end_expected = false;  // a fault ended it on purpose
  bool stop_last = false;     // Process.stop_last
};

struct FaultRecord {
  double at_s = 0.0;
  std::string process;
  std::string action;
  int64_t wall_ns = 0;
};

std::string Dirname(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

std::string SelfDir() {
  char buffer[4096];
  const ssize_t n = readlink("/proc/self/exe", buffer, sizeof(buffer) - 1);
  if (n <= 0) return ".";
  buffer[n] = '\0';
  return Dirname(buffer);
}

std::string Absolute(const std::string& base_dir, const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return base_dir + "/" + path;
}

pid_t Spawn(const std::vector<std::string>& argv) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // Child: its own process group (Ctrl-C reaches the launcher only, which stops the
  // children in order), and a SIGTERM if the launcher dies without cleaning up.
  setpgid(0, 0);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) _exit(127);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execv(args[0], args.data());
  static const char kMsg[] = "harrier_launch: execv failed\n";
  (void)!write(2, kMsg, sizeof(kMsg) - 1);
  _exit(127);
}

std::string DescribeStatus(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "stopped";
}

// Reaps children that ended; returns the first unexpected end it sees.
bool ReapChildren(std::vector<Child>* children, std::string* what) {
  bool died = false;
  for (Child& c : *children) {
    if (c.exited) continue;
    int status = 0;
    if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
      c.exited = true;
      c.status = status;
      if (c.end_expected) {
        spdlog::info("{} (pid {}) {}, as injected", c.name, c.pid, DescribeStatus(status));
        continue;
      }
      if (!died) *what = c.name + " (pid " + std::to_string(c.pid) + ") " + DescribeStatus(status);
      died = true;
    }
  }
  return died;
}

// SIGINT to the children with stop_last == last, then waits (SIGKILL after 5 s) for them.
void StopGroup(std::vector<Child>* children, bool last) {
  // Reverse start order, all signalled at once: the tracker stops before the plant notices
  // it went quiet.
  for (auto it = children->rbegin(); it != children->rend(); ++it) {
    if (!it->exited && it->stop_last == last) {
      kill(it->pid, SIGCONT);  // a process stopped by a fault could not take the SIGINT
      kill(it->pid, SIGINT);
    }
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (Child& c : *children) {
    if (c.stop_last != last) continue;
    while (!c.exited) {
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.exited = true;
        c.status = status;
        break;
      }
      if (std::chrono::steady_clock::now() > end) {
        spdlog::warn("{} did not stop within 5 s of SIGINT: SIGKILL", c.name);
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &status, 0);
        c.exited = true;
        c.status = status;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
}

// The stop_last children (a recorder) only once the others have exited: it then holds
// every sample they published, their last ones included.
void StopChildren(std::vector<Child>* children) {
  StopGroup(children, false);
  StopGroup(children, true);
}

struct Flags {
  double duration_s = -1.0;
  bool keep_flying = false;
  std::string summary_json;
  std::string trace_prefix;  // <prefix>truth.csv and <prefix>trajectory.csv
};

int Run(const NodeOptions& node, const Flags& flags) {
  const auto launch = config::LoadConfigOrThrow<config::Launch>(node.config_path);
  if (launch.process_size() == 0) {
    throw config::ConfigError("invalid configuration:\n" + node.config_path +
                      ": field 'process': at least one process is required");
  }
  const std::string launch_dir = Dirname(node.config_path);
  const std::string bin_dir = SelfDir();
  double duration_s = launch.has_duration_s() ? launch.duration_s() : 12.0;
  if (flags.duration_s >= 0) duration_s = flags.duration_s;
  if (flags.keep_flying) duration_s = 0.0;
  const double progress_s = launch.has_progress_period_s() ? launch.progress_period_s() : 1.0;
  const double startup_timeout_s =
      launch.has_startup_timeout_s() ? launch.startup_timeout_s() : 30.0;
  double target_x = launch.mission().target_x_m();
  double target_z = launch.mission().target_z_m();

  // Check every binary and config before starting anything.
  std::vector<std::vector<std::string>> commands;
  std::map<std::string, int> names;
  for (const auto& p : launch.process()) {
    if (names[p.name()]++ > 0) {
      throw config::ConfigError("invalid configuration:\n" + node.config_path + ": process name '" +
                        p.name() + "' is used twice");
    }
    const std::string exe = p.executable().find('/') == std::string::npos
                                ? bin_dir + "/" + p.executable()
                                : Absolute(launch_dir, p.executable());
    if (access(exe.c_str(), X_OK) != 0) {
      throw config::ConfigError("invalid configuration:\n" + node.config_path + ": process '" + p.name() +
                        "': executable '" + exe + "' not found or not executable");
    }
    std::vector<std::string> argv = {exe};
    if (p.has_config()) {
      const std::string cfg = Absolute(launch_dir, p.config());
      if (access(cfg.c_str(), R_OK) != 0) {
        throw config::ConfigError("invalid configuration:\n" + node.config_path + ": process '" +
                          p.name() + "': config '" + cfg + "' cannot be read");
      }
      argv.insert(argv.end(), {"--config", cfg});
    }
    argv.insert(argv.end(), {"--domain", std::to_string(node.domain_id), "--dds-profiles",
                             node.profiles_file, "--name", p.name()});
    const uint32_t priority = p.realtime_priority() > 0 ? p.realtime_priority() : launch.realtime_priority();
    if (priority > 0) argv.insert(argv.end(), {"--realtime-priority", std::to_string(priority)});
    argv.insert(argv.end(), p.args().begin(), p.args().end());
    commands.push_back(argv);
  }

  for (const auto& f : launch.fault()) {
    static const std::vector<std::string> kActions = {"KILL", "STOP", "CONT", "TERM", "INT",
                                                      "FAIL", "RECOVER", "RESTART"};
    if (names.count(f.process()) == 0) {
      throw config::ConfigError("invalid configuration:\n" + node.config_path + ": fault at " +
                        std::to_string(f.at_s()) + " s: no process named '" + f.process() + "'");
    }
    if (std::find(kActions.begin(), kActions.end(), f.action()) == kActions.end()) {
      throw config::ConfigError("invalid configuration:\n" + node.config_path + ": fault action '" +
                        f.action() + "': must be one of KILL STOP CONT TERM INT FAIL RECOVER RESTART");
    }
  }
  std::vector<const config::Fault*> faults;
  for (const auto& f : launch.fault()) faults.push_back(&f);
  std::stable_sort(faults.begin(), faults.end(),
                   [](const config::Fault* a, const config::Fault* b) { return a->at_s() < b->at_s(); });
  std::size_t next_fault = 0;
  std::vector<FaultRecord> fault_log;

  if (launch.monitor_realtime_priority() > 0) {
    sched_param param{};
    param.sched_priority = static_cast<int>(launch.monitor_realtime_priority());
    if (sched_setscheduler(0, SCHED_FIFO | SCHED_RESET_ON_FORK, &param) != 0) {
      spdlog::warn("monitor SCHED_FIFO priority {} refused ({}): latency figures include the "
                   "monitor's own scheduling",
                   param.sched_priority, std::strerror(errno));
    }
  }
  // Owned by pointer so that they can be deleted before the children stop (see below).
  auto participant = std::make_unique<Participant>(MakeParticipantOptions(node));
  auto monitor = std::make_unique<StackMonitor>(*participant);
  auto mission_writer = std::make_unique<Writer<msg::MissionPubSubType>>(
      *participant, topics::kMission, topics::kMissionWriter);
  msg::Mission mission;
  mission.vehicle_id(launch.mission().vehicle_id());
  mission.mission_id(1);
  mission.target_x_m(target_x);
  mission.target_z_m(target_z);
  mission_writer->Publish(mission);  // TRANSIENT_LOCAL: late joiners get it too
  int next_change = 0;
  double check_from_s = 0.0;  // the check restarts its clock at each target change

  spdlog::info("domain {}, {} processes, run {} s after the plant goes live", node.domain_id,
               commands.size(), duration_s > 0 ? std::to_string(duration_s) : "until Ctrl-C");
  std::vector<Child> children;
  for (std::size_t i = 0; i < commands.size(); ++i) {
    Child c;
    c.name = launch.process(static_cast<int>(i)).name();
    c.stop_last = launch.process(static_cast<int>(i)).stop_last();
    c.argv = commands[i];
    c.pid = Spawn(commands[i]);
    if (c.pid < 0) throw std::runtime_error("fork failed for " + c.name);
    children.push_back(c);
  }

  const auto& check = launch.hover_check();
  const bool checking = launch.has_hover_check();
  const double check_after_s = check.has_check_after_s() ? check.check_after_s() : 10.0;
  const double max_x_err = check.has_max_x_error_m() ? check.max_x_error_m() : 0.05;
  const double max_theta_err_deg =
      check.has_max_theta_error_deg() ? check.max_theta_error_deg() : 1.0;
  double worst_x_err = 0.0;
  double worst_theta_err_deg = 0.0;
  uint64_t checked_samples = 0;
  uint64_t last_truth_count = 0;

  int exit_code = kExitOk;
  std::string died;
  const int64_t trace_epoch_ns = NowNs();
  if (!flags.trace_prefix.empty()) {
    monitor->StartTrace(flags.trace_prefix + "truth.csv", flags.trace_prefix + "trajectory.csv",
                       flags.trace_prefix + "command.csv", trace_epoch_ns);
  }
  const auto start = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point live_at{};
  bool live = false;
  auto next_progress = start;
  while (!ShutdownRequested()) {
    if (ReapChildren(&children, &died)) {
      spdlog::error("{}: stopping the stack", died);
      exit_code = kExitFailure;
      break;
    }
    const auto now = std::chrono::steady_clock::now();
    const StackMonitor::Snapshot snap = monitor->Get();
    if (!live && snap.have_truth && snap.truth.armed()) {
      live = true;
      live_at = now;
      monitor->ResetLatency();  // start-up transients are not the loop's latency
      spdlog::info("plant live after {:.2f} s of start-up (discovery included)",
                   std::chrono::duration<double>(now - start).count());
    }
    if (!live && now - start > std::chrono::duration<double>(startup_timeout_s)) {
      spdlog::error("no process brought the plant live within {:.0f} s", startup_timeout_s);
      exit_code = kExitFailure;
      break;
    }
    const double t_live = live ? std::chrono::duration<double>(now - live_at).count() : 0.0;
    if (live && next_change < launch.mission_change_size() &&
        t_live >= launch.mission_change(next_change).at_s()) {
      const auto& change = launch.mission_change(next_change++);
      target_x = change.target_x_m();
      target_z = change.target_z_m();
      mission.mission_id(mission.mission_id() + 1);
      mission.target_x_m(target_x);
      mission.target_z_m(target_z);
      mission_writer->Publish(mission);
      check_from_s = t_live;
      spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", mission.mission_id(), target_x,
                   target_z);
    }
    while (live && next_fault < faults.size() && t_live >= faults[next_fault]->at_s()) {
      const config::Fault& f = *faults[next_fault++];
      auto it = std::find_if(children.begin(), children.end(),
                             [&](const Child& c) { return c.name == f.process(); });
      FaultRecord record{t_live, f.process(), f.action(), NowNs()};
      if (f.action() == "RESTART") {
        if (!it->exited) {
          spdlog::warn("fault RESTART {}: still running, not restarted", f.process());
        } else {
          std::vector<std::string> argv = it->argv;
          if (f.has_restart_config()) {
            auto cfg = std::find(argv.begin(), argv.end(), "--config");
            if (cfg != argv.end()) *(cfg + 1) = Absolute(launch_dir, f.restart_config());
          }
          it->argv = argv;
          it->pid = Spawn(argv);
          it->exited = false;
          it->end_expected = false;
          spdlog::warn("fault at {:.3f} s: RESTART {} (pid {})", t_live, f.process(), it->pid);
        }
      } else if (!it->exited) {
        const std::map<std::string, int> kSignals = {
            {"KILL", SIGKILL}, {"STOP", SIGSTOP}, {"CONT", SIGCONT}, {"TERM", SIGTERM},
            {"INT", SIGINT},   {"FAIL", SIGUSR1}, {"RECOVER", SIGUSR2}};
        const int sig = kSignals.at(f.action());
        if (sig == SIGKILL || sig == SIGTERM || sig == SIGINT) it->end_expected = true;
        kill(it->pid, sig);
        spdlog::warn("fault at {:.3f} s: {} -> {} (pid {})", t_live, f.action(), f.process(), it->pid);
      }
      fault_log.push_back(record);
    }
    if (live && snap.truths != last_truth_count) {
      last_truth_count = snap.truths;
      if (t_live - check_from_s >= check_after_s) {
        const double x_err = std::abs(snap.truth.state()[0] - target_x);
        const double th_err = std::abs(snap.truth.state()[2] - kPi / 2) * 180.0 / kPi;
        worst_x_err = std::max(worst_x_err, x_err);
        worst_theta_err_deg = std::max(worst_theta_err_deg, th_err);
        ++checked_samples;
      }
    }
    if (now >= next_progress) {
      next_progress += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(progress_s));
      if (snap.have_truth) {
        std::printf("[t=%6.2f s] x=%+8.4f m  z=%+8.4f m  theta=%7.2f deg  mode=%-10s cmds=%llu%s\n",
                    t_live, snap.truth.state()[0], snap.truth.state()[1],
                    snap.truth.state()[2] * 180.0 / kPi,
                    snap.have_command ? ToString(snap.command.mode()) : "none",
                    static_cast<unsigned long long>(snap.truth.commands_received()),
                    snap.truth.safe_command_active() ? "  SAFE COMMAND" : "");
        std::fflush(stdout);
      }
    }
    if (live && duration_s > 0 && t_live >= duration_s) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const StackMonitor::Snapshot final_snap = monitor->Get();
  monitor->StopTrace();
  const auto planner_statuses = monitor->PlannerStatuses();
  const std::string latency_report = monitor->LatencyReport();
  const std::string latency_json = monitor->LatencyJson();
  // Stop watching before the children stop. No Harrier process announces its departure
  // (LeaveDomainsWithoutNotice(), dds.hpp: a Fast DDS 2.9.1 assert can abort a process that
  // handles one), so the children leave by lease expiry, which the launcher would
  // otherwise see as a lost plant and planners.
  monitor.reset();
  mission_writer.reset();
  participant.reset();
  const double run_s = live ? std::chrono::duration<double>(std::chrono::steady_clock::now() - live_at).count() : 0.0;
  StopChildren(&children);
  // A process that was asked to stop and did so cleanly ended with 0.
  for (const Child& c : children) {
    if (c.end_expected) continue;
    if (exit_code == kExitOk && !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0)) {
      spdlog::error("{} {} on shutdown", c.name, DescribeStatus(c.status));
      exit_code = kExitFailure;
    }
  }

  const bool check_ran = checking && checked_samples > 0;
  const bool check_ok =
      check_ran && worst_x_err < max_x_err && worst_theta_err_deg < max_theta_err_deg;
  std::printf("\n=== summary ===\n");
  std::printf("flight time          %.2f s after the plant went live\n", run_s);
  if (final_snap.have_truth) {
    const auto& t = final_snap.truth;
    std::printf("final position       x=%+.4f m z=%+.4f m theta=%.3f deg (target x=%+.3f z=%+.3f)\n",
                t.state()[0], t.state()[1], t.state()[2] * 180.0 / kPi, target_x, target_z);
    std::printf("commands at plant    %llu accepted, %llu refused, longest gap %.2f ms\n",
                static_cast<unsigned long long>(t.commands_received()),
                static_cast<unsigned long long>(t.commands_rejected()),
                1e-6 * static_cast<double>(t.max_command_gap_ns()));
  }
  if (final_snap.have_state) {
    const auto& s = final_snap.state;
    std::printf("estimator            %llu fused, refused %llu non-finite, %llu gated, %llu stale\n",
                static_cast<unsigned long long>(s.fused()),
                static_cast<unsigned long long>(s.rejected_non_finite()),
                static_cast<unsigned long long>(s.rejected_gate()),
                static_cast<unsigned long long>(s.rejected_stale()));
  }
  for (const auto& [id, st] : planner_statuses) {
    std::printf("planner %-12s %llu solves (%.1f per s), %llu failures, last solve %.2f ms, %s\n",
                id.c_str(), static_cast<unsigned long long>(st.solves()),
                run_s > 0 ? static_cast<double>(st.solves()) / run_s : 0.0,
                static_cast<unsigned long long>(st.failures()), 1e3 * st.last_solve_time_s(),
                st.publishing() ? "publishing" : "not publishing");
  }
  if (checking) {
    std::printf("hover check          %s: %.1f s after the last target was set, max |x - x_target| = %.4f m (< %.3f), "
                "max |theta - 90 deg| = %.3f deg (< %.2f), %llu samples\n",
                check_ok ? "PASS" : "FAIL", check_after_s, worst_x_err, max_x_err,
                worst_theta_err_deg, max_theta_err_deg,
                static_cast<unsigned long long>(checked_samples));
  }
  std::printf("latency (loop, after the plant went live):\n%s", latency_report.c_str());
  std::fflush(stdout);
  if (!flags.summary_json.empty()) {
    std::ofstream out(flags.summary_json);
    out << "{\"trace_epoch_ns\": " << trace_epoch_ns << ", \"exit_code\": " << (exit_code != kExitOk ? exit_code : (checking && !check_ok ? 3 : 0))
        << ", \"flight_time_s\": " << run_s << ", \"domain_id\": " << node.domain_id;
    if (final_snap.have_truth) {
      const auto& t = final_snap.truth;
      out << ", \"final_state\": [" << t.state()[0] << ", " << t.state()[1] << ", "
          << t.state()[2] << ", " << t.state()[3] << ", " << t.state()[4] << ", " << t.state()[5]
          << "], \"commands_received\": " << t.commands_received()
          << ", \"max_command_gap_ms\": " << 1e-6 * static_cast<double>(t.max_command_gap_ns());
    }
    out << ", \"planners\": {";
    bool first_planner = true;
    for (const auto& [id, st] : planner_statuses) {
      out << (first_planner ? "" : ", ") << "\"" << id << "\": {\"solves\": " << st.solves()
          << ", \"failures\": " << st.failures() << "}";
      first_planner = false;
    }
    out << "}";
    if (checking) {
      out << ", \"hover_check\": {\"pass\": " << (check_ok ? "true" : "false")
          << ", \"max_x_error_m\": " << worst_x_err
          << ", \"max_theta_error_deg\": " << worst_theta_err_deg
          << ", \"samples\": " << checked_samples << "}";
    }
    out << ", \"faults\": [";
    for (std::size_t i = 0; i < fault_log.size(); ++i) {
      const FaultRecord& f = fault_log[i];
      out << (i ? ", " : "") << "{\"at_s\": " << f.at_s << ", \"process\": \"" << f.process
          << "\", \"action\": \"" << f.action << "\", \"wall_ns\": " << f.wall_ns << "}";
    }
    out << "]";
    out << ", \"latency\": " << latency_json << "}\n";
  }
  if (exit_code != kExitOk) return exit_code;
  if (checking && !check_ok) return 3;
  return kExitOk;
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
      "launch", argc, argv, /*config_required=*/true,
      [&flags](CLI::App& app) {
        app.add_option("--duration", flags.duration_s,
                       "run length after the plant goes live [s] (overrides the file; 0: forever)");
        app.add_flag("--keep-flying", flags.keep_flying, "fly until Ctrl-C");
        app.add_option("--summary-json", flags.summary_json, "also write the summary as JSON");
        app.add_option("--trace", flags.trace_prefix,
                       "write every truth sample, owned trajectory and command to PREFIXtruth.csv, "
                       "PREFIXtrajectory.csv and PREFIXcommand.csv (times from the launcher's "
                       "start, trace_epoch_ns in the summary)");
      },
      [&flags](const harrier::services::NodeOptions& node) {
        return harrier::services::Run(node, flags);
      });
}
