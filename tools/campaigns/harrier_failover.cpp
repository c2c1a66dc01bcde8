// harrier_failover: fault-injection campaign for the hot standby planners.
//
// For each phase (the 6 m maneuver, steady hover) it flies one no-fault run, then N trials
// per fault kind, each on the real multi-process stack (io_bridge, estimator, planner_a
// primary, planner_b standby, tracker) with the fault at a seeded random time:
//   kill       SIGKILL of the primary
//   hang       SIGSTOP of the primary, SIGCONT 1 s later
//   fail       the primary's solver starts failing (SIGUSR1), recovers 1 s later
//   kill_both  SIGKILL of the primary, then of the standby 1 s later (hover LQR fallback)
//   restart    SIGKILL of the primary, restarted 1 s later: it warms up, then takes the
//              plan back once (no flapping: owner changes are counted)
// With --deployment FILE --via netns:PREFIX it flies that description across the rig's
// hosts (deploy/rig.sh; the maneuver phase only) with faults across hosts:
//   link_cut      the primary's host loses its link for 2 s, then gets it back
//   host_crash    every process of the primary's host SIGKILLed at once; its launcher
//                 restarts the planner with its restart_config (as the standby)
//   server_kill   discovery server 0 killed; 1 s later the standby is killed and its
//                 launcher restarts it: it must join again through the other server
//   servers_kill  both discovery servers killed: the flight goes on; the restarted standby
//                 cannot join (reported, and --check expects it)
//   loss          the primary's transport drops 3 % of its DATA messages all along
// Measured per trial from the launcher's traces and summary:
//   switch latency: fault -> first command computed from the standby's trajectory
//     (kill_both: second kill -> first hover-mode command);
//   longest gap between commands seen by io_bridge, beside the machine's own longest stall
//     in the same run (a 5 ms SCHED_FIFO sleep probe in this process, StallProbe): a gap
//     can only be laid at the stack's door by what it adds to that. The probe's stalls
//     (gaps over 2 periods) go to machine_stalls.csv on the trace time axis, and the part of
//     the switch window they cover is reported beside each switch;
//   RMS x error over the run against the no-fault run with the same seed;
//   non-owner samples that reached the control law: commands computed from the standby's
//     trajectory while the primary was healthy (after its first plan and before the
//     fault, or after it took the plan back), or from the primary while it was dead or
//     hung (a conservative count: a primary that misses its deadline under load loses
//     the plan legitimately, and such samples are counted too);
//     Of these, the samples from a planner that was dead, hung or failing are counted
//     apart: none may ever reach the control law (--check asserts it); the rest are a
//     healthy primary losing the plan for a moment because it missed its 50 ms deadline
//     (this machine stalls threads for ~100 ms at p99), which --check reports only;
//   converged: mean |x error| over the last 2 s < --converged-band (5 cm).
// Prints per fault kind p50 / p99 / max of the switch latency and the rest; writes
// summary.json (a number that is not finite, e.g. the switch latency of a trial that never
// switched, is null) and trials.csv in --out.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "harrier/services/latency.hpp"
#include "harrier/config/json_file.hpp"
#include "tool_util.hpp"

namespace {

using harrier::tools::Fmt;
using harrier::config::Json;
using harrier::config::NumberOr;
using harrier::config::ReadJsonFile;
using harrier::tools::SplitCsv;
using harrier::tools::WriteFile;
using harrier::config::WriteJsonFile;

struct Phase {
  std::string name;
  double initial_x_m;
  double duration_s;
  double fault_min_s;
  double fault_max_s;
};

struct Trial {
  std::string phase;
  std::string kind;
  int index = 0;
  double fault_s = 0.0;   // plant-live time of the (first) fault
  double recover_s = NAN; // CONT / RECOVER / second kill
  int launch_exit = -1;
  double switch_latency_ms = NAN;
  double max_command_gap_ms = NAN;
  double machine_gap_ms = NAN;  // the machine's own longest stall in the same run (StallProbe)
  double stall_in_switch_ms = 0.0;  // machine stall time inside [fault, fault + switch]
  double rms_x_err_m = NAN;
  double final_abs_x_m = NAN;
  int non_owner_samples = 0;    // all: see the header
  int from_failed_planner = 0;  // the part from a planner that was dead, hung or failing
  int owner_changes = 0;
  int owner_changes_after_recovery = 0;  // link_cut: after the link came back (flapping)
  // The primary had not flown a plan yet when the fault came (it was still warming up):
  // the standby's first plan is then its start-up, not a switch, and is not counted.
  bool before_primary = false;
  // link_cut: a command from the primary's plan after its link came back (redundancy
  // restored).
  bool primary_back = false;
  bool standby_discovered_at_end = true;  // server kinds: the restarted standby joined again
  bool converged = false;
};

const std::vector<std::string> kLocalKinds = {"kill", "hang", "fail", "kill_both", "restart"};
const std::vector<std::string> kHostKinds = {"link_cut", "host_crash", "server_kill",
                                             "servers_kill", "loss"};

// Kinds after which the standby must take the plan over.
bool ExpectsSwitch(const std::string& kind) {
  return kind != "server_kill" && kind != "servers_kill" && kind != "loss";
}

// A stall of the machine (StallProbe) on the launcher's trace time axis [s].
struct StallInterval {
  double start_s;
  double end_s;
  double gap_ms;
};

struct TraceSummary {
  double rms_x_err = NAN;
  double final_abs_x = NAN;   // mean |x error| over the last 2 s of the run
  double live_t0 = NAN;  // trace time at which the plant went live
};

TraceSummary ReadTruth(const std::string& dir) {
  TraceSummary t;
  std::ifstream in(dir + "/truth.csv");
  std::string line;
  std::getline(in, line);
  double sum = 0.0;
  std::size_t n = 0;
  std::vector<std::pair<double, double>> tail;  // (t, |x|)
  while (std::getline(in, line)) {
    const auto f = SplitCsv(line);
    if (f.size() < 11 || f[9] != "1") continue;
    const double ts = std::stod(f[0]);
    if (std::isnan(t.live_t0)) t.live_t0 = ts;
    const double x = std::stod(f[1]);
    sum += x * x;
    ++n;
    tail.emplace_back(ts, std::abs(x));
  }
  if (n > 0) t.rms_x_err = std::sqrt(sum / static_cast<double>(n));
  if (!tail.empty()) {
    double acc = 0.0;
    int count = 0;
    for (const auto& [ts, ax] : tail) {
      if (ts >= tail.back().first - 2.0) {
        acc += ax;
        ++count;
      }
    }
    t.final_abs_x = acc / count;
  }
  return t;
}

// Plant-live time of the launcher's n-th fault, on the trace time axis (NAN when its
// summary has none).
double FaultTraceTime(const Json& summary, std::size_t n) {
  const double epoch = NumberOr(summary, "trace_epoch_ns", NAN);
  if (!summary.is_object()) return NAN;
  const auto faults = summary.find("faults");
  if (faults == summary.end() || !faults->is_array() || n >= faults->size()) return NAN;
  const double wall = NumberOr((*faults)[n], "wall_ns", NAN);
  return 1e-9 * (wall - epoch);
}

void AnalyseCommands(const std::string& dir, const std::string& kind, double fault_t,
                     double second_t, double grace_s, Trial* trial) {
  std::ifstream in(dir + "/command.csv");
  std::string line;
  std::getline(in, line);
  std::string last_source;
  bool primary_back = false;  // after hang/fail: the primary took the plan back
  bool primary_seen = false;  // the standby owns the plan legitimately until the primary
                              // has warmed up and published for the first time
  while (std::getline(in, line)) {
    const auto f = SplitCsv(line);
    if (f.size() < 3) continue;
    const double t = std::stod(f[0]);
    const int mode = std::stoi(f[1]);
    const std::string source = f[2];
    if (!source.empty() && !last_source.empty() && source != last_source) {
      ++trial->owner_changes;
      if (t >= second_t) ++trial->owner_changes_after_recovery;
    }
    if (!source.empty()) last_source = source;
    if (source == "planner_a") primary_seen = true;
    if (t >= fault_t && !primary_seen && !trial->before_primary && ExpectsSwitch(kind) &&
        std::isnan(trial->switch_latency_ms)) {
      trial->before_primary = true;
    }
    if (t < fault_t || !ExpectsSwitch(kind)) {
      if (source == "planner_b" && primary_seen) ++trial->non_owner_samples;
      continue;
    }
    // A plan published before the fault stays the owner's until the 50 ms deadline expires
    // after its last (re)publication (keep-alive every 20 ms, plus one solve in flight):
    // commands computed from it within the grace (--grace-ms, 100 ms) of the fault are the
    // switch itself. After both planners died the tracker flies the last plan for
    // trajectory_timeout (0.25 s).
    const double kGraceS = grace_s;
    const double kLastPlanS = 0.25 + kGraceS;
    if (kind == "kill_both") {
      if (t >= second_t && std::isnan(trial->switch_latency_ms) && mode == 0) {
        trial->switch_latency_ms = 1e3 * (t - second_t);
      }
      if (source == "planner_a") {
        ++trial->non_owner_samples;
        if (t > fault_t + kGraceS) ++trial->from_failed_planner;
      }
      if (t >= second_t + kLastPlanS && source == "planner_b") {
        ++trial->non_owner_samples;
        ++trial->from_failed_planner;
      }
      continue;
    }
    if (source == "planner_b" && std::isnan(trial->switch_latency_ms)) {
      trial->switch_latency_ms = 1e3 * (t - fault_t);
    }
    // A crashed host's planner comes back as the standby: none of its samples may own.
    if (kind == "kill" || kind == "host_crash") {
      if (source == "planner_a") {
        ++trial->non_owner_samples;
        if (t > fault_t + kGraceS) ++trial->from_failed_planner;
      }
    } else {
      if (source == "planner_a" && t < second_t) {
        ++trial->non_owner_samples;
        if (t > fault_t + kGraceS) ++trial->from_failed_planner;
      }
      if (source == "planner_a" && t >= second_t) primary_back = true;
      trial->primary_back = trial->primary_back || primary_back;
      if (source == "planner_b" && primary_back) ++trial->non_owner_samples;
    }
  }
}

struct Options {
  int trials = 30;
  unsigned seed = 1;
  std::vector<std::string> kinds = {"kill", "hang", "fail", "kill_both", "restart"};
  bool check = false;
  double converged_band_m = 0.05;
  double grace_ms = 100.0;
  std::vector<std::string> phases = {"maneuver", "hover"};
  std::string out_dir = "failover";
  int domain = 160;
  std::string deploy_dir = HARRIER_DEPLOY_DIR;
  std::string deployment;  // fly this description across hosts instead of one host
  std::string via;         // netns:PREFIX
};

void AddOptions(CLI::App* app, Options* o) {
  app->add_option("--trials", o->trials, "trials per fault kind and phase")
      ->check(CLI::Range(1, 10000));
  app->add_option("--seed", o->seed, "seed of the fault times");
  app->add_option("--faults", o->kinds, "fault kinds")
      ->delimiter(',')
      ->check(CLI::IsMember({"kill", "hang", "fail", "kill_both", "restart", "link_cut",
                             "host_crash", "server_kill", "servers_kill", "loss"}));
  app->add_option("--converged-band", o->converged_band_m,
                  "final |x error| counted as converged [m]")
      ->check(CLI::Range(0.001, 10.0));
  app->add_option("--grace-ms", o->grace_ms,
                  "after a fault, commands from the failed planner's last plan within this time "
                  "are the switch itself, later ones count as from a failed planner")
      ->check(CLI::Range(0.0, 10000.0));
  app->add_flag("--check", o->check,
                "exit 1 unless every trial switched, converged, kept its processes alive and "
                "let no sample of a dead, hung or failing planner reach the control law (for "
                "ctest; timing and spurious switches are reported, not checked)");
  app->add_option("--phases", o->phases, "maneuver and/or hover")
      ->delimiter(',')
      ->check(CLI::IsMember({"maneuver", "hover"}));
  app->add_option("--out", o->out_dir,
                  "output directory (summary.json: non-finite numbers as null)");
  app->add_option("--domain", o->domain, "DDS domain of the runs")->check(CLI::Range(0, 232));
  app->add_option("--deploy-dir", o->deploy_dir, "where the process configs are");
  app->add_option("--deployment", o->deployment,
                  "fly this deployment description across hosts (kinds link_cut, host_crash, "
                  "server_kill, servers_kill, loss; the maneuver phase)");
  app->add_option("--via", o->via, "with --deployment: netns:PREFIX, the rig of deploy/rig.sh");
}

// Where the runs are written and what flies them.
struct Campaign {
  Options options;
  std::string bin;  // the build's bin/, beside this tool
};

// The process configs and launch file of one run of `phase` in `dir`, with `faults`
// (launch-file fault entries) appended.
void WriteLaunch(const Campaign& c, const Phase& phase, const std::string& dir,
                 const std::string& faults) {
  const std::string& bin = c.bin;
  const std::string& deploy_dir = c.options.deploy_dir;
  std::filesystem::create_directories(dir);
  WriteFile(dir + "/io_bridge.pbtxt",
            "backend: \"sim\"\nmeasurement_rate_hz: 200\ntruth_rate_hz: 100\n"
            "command_timeout_s: 0.12\nhold_until_first_command: true\n"
            "sim { integration_rate_hz: 1000 actuator_tau_s: 0.02 seed: " +
                std::to_string(c.options.seed) + " initial_state: [" +
                Fmt("%.6f", phase.initial_x_m) + ", 0, 1.5707963267948966, 0, 0, 0] }\n");
  WriteFile(
      dir + "/launch.pbtxt",
      "process { name: \"io_bridge\" executable: \"" + bin +
          "/io_bridge\" config: \"io_bridge.pbtxt\" realtime_priority: 30 }\n"
          "process { name: \"estimator\" executable: \"" +
          bin + "/estimator\" config: \"" + deploy_dir +
          "/estimator.pbtxt\" realtime_priority: 25 }\n"
          "process { name: \"planner_a\" executable: \"" +
          bin + "/planner\" config: \"" + deploy_dir +
          "/planner_a.pbtxt\" realtime_priority: 1 }\n"
          "process { name: \"planner_b\" executable: \"" +
          bin + "/planner\" config: \"" + deploy_dir +
          "/planner_b.pbtxt\" realtime_priority: 1 }\n"
          "process { name: \"tracker\" executable: \"" +
          bin + "/tracker\" config: \"" + deploy_dir +
          "/mpc_tracker.pbtxt\" realtime_priority: 25 }\n"
          "duration_s: " +
          Fmt("%.3f", phase.duration_s) +
          "\nprogress_period_s: 5\n"
          "mission { vehicle_id: 0 target_x_m: 0 target_z_m: 0 }\nmonitor_realtime_priority: 20\n" +
          faults);
}

// A copy of the deployment description with `faults` appended, its relative paths still
// resolved against the original's folder.
void WriteDeployment(const Campaign& c, const std::string& dir, const std::string& faults) {
  std::filesystem::create_directories(dir);
  std::ifstream in(c.options.deployment);
  std::stringstream text;
  text << in.rdbuf();
  const std::string original_dir =
      std::filesystem::absolute(c.options.deployment).parent_path().string();
  WriteFile(dir + "/deployment.pbtxt",
            text.str() + "\nconfig_dir: \"" + original_dir + "\"\n" + faults);
}

// Flies the run in `dir`, with a probe of the machine's own stalls beside it: a command gap
// at io_bridge cannot be shorter than the longest stall of the machine in that window.
// The stalls go to DIR/machine_stalls.csv on the launcher's trace time axis. Returns the
// launcher's exit code.
int Fly(const Campaign& c, const std::string& dir, double* machine_gap_ms,
        std::vector<StallInterval>* stalls) {
  const harrier::tools::StallProbe probe;
  std::vector<std::string> argv = {c.bin + "/harrier_launch", "--trace", dir + "/",
                                   "--summary-json", dir + "/summary.json"};
  if (c.options.deployment.empty()) {
    argv.insert(argv.end(), {"--config", dir + "/launch.pbtxt", "--domain",
                             std::to_string(c.options.domain)});
  } else {
    argv.insert(argv.end(), {"--deployment", dir + "/deployment.pbtxt", "--via", c.options.via,
                             "--run-dir", dir + "/run", "--duration", "14"});
  }
  const int rc = harrier::tools::RunAndWait(argv, dir + "/launch.log");
  *machine_gap_ms = probe.MaxGapMs();
  const double epoch_ns = NumberOr(ReadJsonFile(dir + "/summary.json"), "trace_epoch_ns", NAN);
  std::ofstream out(dir + "/machine_stalls.csv");
  out << "start_s,end_s,gap_ms\n";
  stalls->clear();
  for (const auto& st : probe.Stalls()) {
    const double end_s = 1e-9 * (static_cast<double>(st.end_ns) - epoch_ns);
    stalls->push_back({end_s - 1e-3 * st.gap_ms, end_s, st.gap_ms});
    out << stalls->back().start_s << "," << end_s << "," << st.gap_ms << "\n";
  }
  return rc;
}

// The no-fault run of a phase: what the machine does without a fault.
struct Baseline {
  TraceSummary truth;
  double gap_ms = NAN;  // its own longest command gap
};

Baseline FlyBaseline(const Campaign& c, const Phase& phase) {
  const std::string dir = c.options.out_dir + "/" + phase.name + "_nofault";
  if (c.options.deployment.empty()) {
    WriteLaunch(c, phase, dir, "");
  } else {
    WriteDeployment(c, dir, "");
  }
  double machine_ms = NAN;
  std::vector<StallInterval> stalls;
  const int rc = Fly(c, dir, &machine_ms, &stalls);
  Baseline base;
  base.truth = ReadTruth(dir);
  base.gap_ms = NumberOr(ReadJsonFile(dir + "/summary.json"), "max_command_gap_ms", NAN);
  std::printf(
      "%s: no-fault run exit %d, RMS x error %.4f m, mean |x| over the last 2 s %.4f m, "
      "longest command gap %.1f ms (the machine's own longest stall %.1f ms)\n",
      phase.name.c_str(), rc, base.truth.rms_x_err, base.truth.final_abs_x, base.gap_ms,
      machine_ms);
  std::fflush(stdout);
  return base;
}

// The launch-file faults of one trial of `kind`, the first at `at_s`, the second 1 s later.
std::string FaultsOf(const std::string& kind, double at_s) {
  const double second = at_s + 1.0;
  std::string faults;
  auto fault = [&](double at, const char* process, const char* action) {
    faults += "fault { at_s: " + Fmt("%.4f", at) + " process: \"" + process + "\" action: \"" +
              action + "\" }\n";
  };
  if (kind == "kill") {
    fault(at_s, "planner_a", "KILL");
  } else if (kind == "hang") {
    fault(at_s, "planner_a", "STOP");
    fault(second, "planner_a", "CONT");
  } else if (kind == "fail") {
    fault(at_s, "planner_a", "FAIL");
    fault(second, "planner_a", "RECOVER");
  } else if (kind == "kill_both") {
    fault(at_s, "planner_a", "KILL");
    fault(second, "planner_b", "KILL");
  } else {
    fault(at_s, "planner_a", "KILL");
    fault(second, "planner_a", "RESTART");
  }
  return faults;
}

// The deployment faults of one trial of a cross-host `kind`, the first at `at_s`.
std::string HostFaultsOf(const std::string& kind, double at_s) {
  std::string faults;
  auto fault = [&](double at, const char* what, const char* who_field, const char* who) {
    faults += "fault { at_s: " + Fmt("%.4f", at) + " kind: " + what + " " + who_field + ": \"" +
              who + "\" }\n";
  };
  if (kind == "link_cut") {
    fault(at_s, "LINK_DOWN", "host", "planner_a");
    fault(at_s + 2.0, "LINK_UP", "host", "planner_a");
  } else if (kind == "host_crash") {
    fault(at_s, "HOST_CRASH", "host", "planner_a");
  } else if (kind == "server_kill") {
    fault(at_s, "KILL", "process", "discovery_server_0");
    fault(at_s + 1.0, "KILL", "process", "planner_b");
  } else if (kind == "servers_kill") {
    fault(at_s, "KILL", "process", "discovery_server_0");
    fault(at_s, "KILL", "process", "discovery_server_1");
    fault(at_s + 1.0, "KILL", "process", "planner_b");
  } else {
    faults += "fault { kind: DATA_LOSS process: \"planner_a\" percent: 3 }\n";
  }
  return faults;
}

// Flies trial `t` (phase, kind, index and fault time set) and measures it.
void FlyTrial(const Campaign& c, const Phase& phase, Trial* t) {
  const std::string dir =
      c.options.out_dir + "/" + phase.name + "_" + t->kind + "_" + std::to_string(t->index);
  if (c.options.deployment.empty()) {
    WriteLaunch(c, phase, dir, FaultsOf(t->kind, t->fault_s));
  } else {
    WriteDeployment(c, dir, HostFaultsOf(t->kind, t->fault_s));
  }
  std::vector<StallInterval> stalls;
  t->launch_exit = Fly(c, dir, &t->machine_gap_ms, &stalls);
  const Json summary = ReadJsonFile(dir + "/summary.json");
  t->max_command_gap_ms = NumberOr(summary, "max_command_gap_ms", NAN);
  const TraceSummary truth = ReadTruth(dir);
  t->rms_x_err_m = truth.rms_x_err;
  t->final_abs_x_m = truth.final_abs_x;
  t->converged = std::isfinite(truth.final_abs_x) && truth.final_abs_x < c.options.converged_band_m;
  const double fault_trace_t = t->kind == "loss" ? 0.0 : FaultTraceTime(summary, 0);
  const double second_trace_t =
      t->kind == "host_crash" || t->kind == "loss" ? NAN
      : t->kind == "servers_kill"                  ? FaultTraceTime(summary, 2)
                                                   : FaultTraceTime(summary, 1);
  t->recover_s = t->fault_s + (t->kind == "link_cut" ? 2.0 : 1.0);
  // After the standby was killed, did a new planner_b join? (A dead one stays listed
  // while no server is left to tell the others that it went.)
  if (t->kind == "server_kill" || t->kind == "servers_kill") {
    const std::size_t kill = t->kind == "server_kill" ? 1 : 2;
    const bool logged = summary.contains("faults") && summary["faults"].is_array() &&
                        summary["faults"].size() > kill;
    const double kill_ns = logged ? NumberOr(summary["faults"][kill], "wall_ns", NAN) : NAN;
    const double joined_ns = summary.contains("participants_discovered_ns")
                                 ? NumberOr(summary["participants_discovered_ns"], "planner_b", NAN)
                                 : NAN;
    t->standby_discovered_at_end = joined_ns > kill_ns;
  }
  AnalyseCommands(dir, t->kind, fault_trace_t,
                  std::isfinite(second_trace_t) ? second_trace_t : 1e18, 1e-3 * c.options.grace_ms,
                  t);
  if (t->before_primary) t->switch_latency_ms = NAN;
  // How much of the switch window the machine spent stalled.
  const double switch_from_s = t->kind == "kill_both" ? second_trace_t : fault_trace_t;
  const double switch_to_s = switch_from_s + 1e-3 * t->switch_latency_ms;
  for (const StallInterval& st : stalls) {
    if (!std::isfinite(switch_to_s)) break;
    t->stall_in_switch_ms +=
        1e3 * std::max(0.0, std::min(st.end_s, switch_to_s) - std::max(st.start_s, switch_from_s));
  }
}

void ReportTrial(const Trial& t, const Baseline& base, std::ofstream* csv) {
  *csv << t.phase << "," << t.kind << "," << t.index << "," << t.fault_s << "," << t.launch_exit
       << "," << t.switch_latency_ms << "," << t.max_command_gap_ms << "," << t.machine_gap_ms
       << "," << t.rms_x_err_m << "," << base.truth.rms_x_err << "," << t.final_abs_x_m << ","
       << t.non_owner_samples << "," << t.from_failed_planner << "," << t.owner_changes << ","
       << (t.converged ? 1 : 0) << "\n";
  csv->flush();
  std::printf(
      "  %s %-9s #%-3d fault at %5.2f s: switch %7.1f ms (machine stalled %.0f ms of "
      "it), max gap %6.1f ms (machine %5.1f ms), RMS x %.4f m (no fault %.4f), "
      "non-owner %d (from a failed planner %d), owner changes %d (%d after recovery)%s, %s\n",
      t.phase.c_str(), t.kind.c_str(), t.index, t.fault_s, t.switch_latency_ms,
      t.stall_in_switch_ms, t.max_command_gap_ms, t.machine_gap_ms, t.rms_x_err_m,
      base.truth.rms_x_err, t.non_owner_samples, t.from_failed_planner, t.owner_changes,
      t.owner_changes_after_recovery,
      t.standby_discovered_at_end ? "" : ", standby NOT discovered at the end",
      t.converged ? "converged" : "NOT converged");
  std::fflush(stdout);
}

// One line over the trials of one fault kind in one phase.
void PrintKindSummary(const std::string& phase, const std::string& kind,
                      const std::vector<Trial>& results, const Baseline& base) {
  harrier::services::SampleStats latency;
  double max_gap = 0.0, worst_ratio = 0.0, max_machine = 0.0;
  int non_owner = 0, from_failed = 0, converged = 0, n = 0, missing = 0;
  int max_after_recovery = 0, standby_back = 0, before_primary = 0, primary_back = 0;
  int within_2_periods = 0;        // longest gap <= 10 ms
  int beyond_machine = 0;          // longest gap > the machine's own stall + 10 ms
  int slow = 0, slow_stalled = 0;  // switches > 100 ms; of them, with >= 20 ms of stall
  for (const Trial& t : results) {
    if (t.phase != phase || t.kind != kind) continue;
    ++n;
    if (t.before_primary) {
      ++before_primary;
    } else if (std::isfinite(t.switch_latency_ms)) {
      latency.Add(t.switch_latency_ms);
    } else {
      ++missing;
    }
    if (std::isfinite(t.max_command_gap_ms)) max_gap = std::max(max_gap, t.max_command_gap_ms);
    if (std::isfinite(t.machine_gap_ms)) max_machine = std::max(max_machine, t.machine_gap_ms);
    within_2_periods += t.max_command_gap_ms <= 10.0 ? 1 : 0;
    beyond_machine += t.max_command_gap_ms > t.machine_gap_ms + 10.0 ? 1 : 0;
    if (t.switch_latency_ms > 100.0) {
      ++slow;
      slow_stalled += t.stall_in_switch_ms >= 20.0 ? 1 : 0;
    }
    if (std::isfinite(t.rms_x_err_m) && base.truth.rms_x_err > 0) {
      worst_ratio = std::max(worst_ratio, t.rms_x_err_m / base.truth.rms_x_err);
    }
    non_owner += t.non_owner_samples;
    from_failed += t.from_failed_planner;
    max_after_recovery = std::max(max_after_recovery, t.owner_changes_after_recovery);
    primary_back += t.primary_back ? 1 : 0;
    standby_back += t.standby_discovered_at_end ? 1 : 0;
    converged += t.converged ? 1 : 0;
  }
  std::printf(
      "%s %-9s %d trials: switch latency p50 %.1f ms, p99 %.1f ms, max %.1f ms (%d faults "
      "before the primary's first plan, not counted; %d without a switch; %d over 100 ms, %d "
      "of them with >= 20 ms of machine stall "
      "inside); longest command gap %.1f ms (no-fault run %.1f ms), <= 2 "
      "periods in %d/%d trials, more than 2 periods beyond the machine's own longest "
      "stall (max %.1f ms) in %d/%d; worst RMS x error %.3f x the "
      "no-fault run; non-owner samples %d (from a failed planner %d); at most %d owner "
      "changes after recovery; primary flying again after recovery %d/%d; standby discovered "
      "at the end %d/%d; converged %d/%d\n",
      phase.c_str(), kind.c_str(), n, latency.Percentile(50), latency.Percentile(99), latency.Max(),
      before_primary, missing, slow, slow_stalled, max_gap, base.gap_ms, within_2_periods, n, max_machine,
      beyond_machine, n, worst_ratio, non_owner, from_failed, max_after_recovery, primary_back, n,
      standby_back, n, converged, n);
}

// The no-fault run of `phase`, then every trial of every fault kind (fault times drawn
// from `rng` in that order), then one line per kind.
void RunPhase(const Campaign& c, const Phase& phase, std::mt19937* rng, std::ofstream* csv,
              std::vector<Trial>* results) {
  const Baseline base = FlyBaseline(c, phase);
  std::uniform_real_distribution<double> fault_time(phase.fault_min_s, phase.fault_max_s);
  for (const std::string& kind : c.options.kinds) {
    for (int i = 0; i < c.options.trials; ++i) {
      Trial t;
      t.phase = phase.name;
      t.kind = kind;
      t.index = i;
      t.fault_s = fault_time(*rng);
      FlyTrial(c, phase, &t);
      ReportTrial(t, base, csv);
      results->push_back(t);
    }
  }
  for (const std::string& kind : c.options.kinds)
    PrintKindSummary(phase.name, kind, *results, base);
}

Json SummaryJson(unsigned seed, const std::vector<Trial>& results) {
  Json trials = Json::array();
  for (const Trial& t : results) {
    trials.push_back({{"phase", t.phase},
                      {"kind", t.kind},
                      {"trial", t.index},
                      {"fault_s", t.fault_s},
                      {"launch_exit", t.launch_exit},
                      {"switch_latency_ms", t.switch_latency_ms},
                      {"max_command_gap_ms", t.max_command_gap_ms},
                      {"machine_gap_ms", t.machine_gap_ms},
                      {"stall_in_switch_ms", t.stall_in_switch_ms},
                      {"rms_x_err_m", t.rms_x_err_m},
                      {"non_owner_samples", t.non_owner_samples},
                      {"from_failed_planner", t.from_failed_planner},
                      {"owner_changes", t.owner_changes},
                      {"owner_changes_after_recovery", t.owner_changes_after_recovery},
                      {"before_primary", t.before_primary},
                      {"primary_back", t.primary_back},
                      {"standby_discovered_at_end", t.standby_discovered_at_end},
                      {"converged", t.converged}});
  }
  return {{"seed", seed}, {"trials", std::move(trials)}};
}

// --check: 1 when a trial did not switch, let a sample of a failed planner through, did not
// converge or lost a process.
int CheckTrials(const std::vector<Trial>& results) {
  int bad = 0;
  for (const Trial& t : results) {
    const bool rejoin_as_expected = t.kind == "servers_kill" ? !t.standby_discovered_at_end
                                                             : t.standby_discovered_at_end;
    // A killed discovery server is never restarted: its host's launcher then ends with 1.
    const bool lost_process = t.launch_exit == 1 && t.kind != "server_kill" && t.kind != "servers_kill";
    if ((ExpectsSwitch(t.kind) && !t.before_primary && !std::isfinite(t.switch_latency_ms)) ||
        t.from_failed_planner > 0 || !t.converged || lost_process ||
        t.owner_changes_after_recovery > 1 || !rejoin_as_expected) {
      std::printf(
          "FAIL: %s %s #%d (switch %.1f ms, samples from a failed planner %d, %s, "
          "launch exit %d, %d owner changes after recovery, standby %sdiscovered at the end)\n",
          t.phase.c_str(), t.kind.c_str(), t.index, t.switch_latency_ms, t.from_failed_planner,
          t.converged ? "converged" : "not converged", t.launch_exit,
          t.owner_changes_after_recovery, t.standby_discovered_at_end ? "" : "not ");
      ++bad;
    }
  }
  return bad > 0 ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Harrier: hot standby planner failover campaign"};
  Campaign campaign;
  AddOptions(&app, &campaign.options);
  CLI11_PARSE(app, argc, argv);
  Options& options = campaign.options;
  const std::vector<std::string>& allowed = options.deployment.empty() ? kLocalKinds : kHostKinds;
  if (options.deployment.empty() != options.via.empty()) {
    std::fprintf(stderr, "harrier_failover: --deployment and --via go together\n");
    return 2;
  }
  if (!options.deployment.empty()) {
    if (app.count("--faults") == 0) options.kinds = {"link_cut", "host_crash"};
    options.phases = {"maneuver"};
  }
  for (const std::string& kind : options.kinds) {
    if (std::find(allowed.begin(), allowed.end(), kind) == allowed.end()) {
      std::fprintf(stderr, "harrier_failover: fault kind '%s' %s\n", kind.c_str(),
                   options.deployment.empty() ? "needs --deployment and --via"
                                              : "is a single-host kind (drop --deployment)");
      return 2;
    }
  }

  const std::vector<Phase> all_phases = {{"maneuver", -6.0, 14.0, 1.0, 7.0},
                                         {"hover", 0.0, 8.0, 2.0, 5.0}};
  std::mt19937 rng(options.seed);
  campaign.bin = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  std::filesystem::create_directories(options.out_dir);
  std::vector<Trial> results;
  std::ofstream csv(options.out_dir + "/trials.csv");
  csv << "phase,kind,trial,fault_s,launch_exit,switch_latency_ms,max_command_gap_ms,machine_gap_ms,rms_x_err_m,"
         "baseline_rms_x_err_m,final_abs_x_m,non_owner_samples,from_failed_planner,owner_changes,"
         "converged\n";
  for (const Phase& phase : all_phases) {
    if (std::find(options.phases.begin(), options.phases.end(), phase.name) ==
        options.phases.end()) {
      continue;
    }
    RunPhase(campaign, phase, &rng, &csv, &results);
  }
  WriteJsonFile(options.out_dir + "/summary.json", SummaryJson(options.seed, results));
  return options.check ? CheckTrials(results) : 0;
}
