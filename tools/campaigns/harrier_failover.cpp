// harrier_failover: fault-injection campaign for the hot standby planners and the rest of
// the chain.
//
// For each phase it flies one no-fault run, then N trials per fault kind, each on the real
// multi-process stack (io_bridge, estimator, planner_a primary, planner_b standby, tracker)
// with the fault at a seeded random time after the plant goes live:
//   phases    maneuver  the 6 m maneuver, faults 1-7 s in, its hover check from 20 s
//             start     the same, faults in its first 2 s (the plant's first 2 s: the
//                       tracker arms the plant with the maneuver's first plan)
//             hover     steady hover at the target, faults 2-5 s in
//   kinds (one host)
//     kill       SIGKILL of the primary
//     hang       SIGSTOP of the primary, SIGCONT 1 s later
//     fail       the primary's solver starts failing (SIGUSR1), recovers 1 s later
//     kill_both  SIGKILL of the primary, then of the standby 1 s later (hover fallback)
//     restart    SIGKILL of the primary, restarted 1 s later: it warms up, then takes the
//                plan back once (no flapping: owner changes are counted)
//   kinds (--deployment FILE --via netns:PREFIX, the rig of deploy/rig.sh)
//     link_cut      the primary's host loses its link for --cut-s, then gets it back
//     host_cut      each host of --cut-hosts (default: every host) loses its link for
//                   --cut-s; reported per host as host_cut:NAME
//     host_crash    every process of the primary's host SIGKILLed at once; its launcher
//                   restarts the planner with its restart_set (as the standby)
//     server_kill   discovery server 0 killed; 1 s later the standby is killed and its
//                   launcher restarts it: it must join again through the other server
//     servers_kill  both discovery servers killed: the flight goes on; the restarted standby
//                   cannot join (reported, and --check expects it)
//     loss          the primary's transport drops 3 % of its DATA messages all along
// The configurations flown are the deployed ones: each trial's launch file is an overlay of
// deploy/stack.launch.pbtxt (or a copy of the deployment description) that changes only the
// fault entries, the flight length and hover check, and, in a `set`, io_bridge's seed and
// initial state (--dry-run writes them for harrier_deploy drift).
//
// Measured per trial from the launcher's traces and summary (harrier::analysis):
//   switch latency: fault -> first command computed from the standby's trajectory
//     (kill_both: second fault -> first hover-mode command); "none" when it never switched;
//   samples of a failed planner at the control law: commands from the primary's plan later
//     than --grace-ms after it died, hung or began to fail (none may ever reach the law);
//     non-owner samples count every spurious one, a healthy primary missing its 50 ms
//     deadline in a machine stall included;
//   host cuts: the worst excursion from the position at the cut until 1 s after the link
//     returned (x, z, pitch), the time io_bridge's hover hold flew, and how long after the
//     link returned the plant was under the tracker again;
//   every process rejoined: nothing silent and every expected endpoint discovered at the end;
//   the hover check of the flight's last seconds, and converged (mean |x error| over the
//     last 2 s < --converged-band);
//   the longest command gap at io_bridge beside the machine's own longest stall in the same
//     run (a 5 ms SCHED_FIFO sleep probe in this process, StallProbe).
// Prints one line per trial and per fault kind (p50 / p99 / max); writes summary.json (a
// number that is not finite is null) and trials.csv with the same fields in --out.
// --check: exit 1 unless every trial did what its kind expects: the switch, no sample of a
// failed planner at the control law, the primary flying a plan before any fault, the hover
// check and convergence, every process alive and rejoined, no flapping, the plant under the
// tracker again after a cut, and in hover a cut moving the vehicle at most
// --max-cut-excursion-m and pitching it at most --max-cut-pitch-deg.
#include <google/protobuf/text_format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "deployment.hpp"
#include "harrier/analysis/traces.hpp"
#include "harrier/config/config.hpp"
#include "harrier/config/json_file.hpp"
#include "harrier/services/latency.hpp"
#include "io_bridge_config.pb.h"
#include "launch_config.pb.h"
#include "launch_description.hpp"
#include "tool_util.hpp"

namespace {

namespace analysis = harrier::analysis;
namespace config = harrier::config;
namespace deploy = harrier::deploy;
namespace launch = harrier::launch;
using config::Json;
using config::NumberOr;
using config::ReadJsonFile;
using harrier::tools::WriteFile;

constexpr double kNan = analysis::kNan;

struct Phase {
  std::string name;
  double initial_x_m;
  double duration_s;
  double fault_min_s;
  double fault_max_s;
  double check_after_s;  // the hover check's window starts here (after the plant went live)
};

// The maneuver's hover check is the deployed one (deploy/scenarios/mpc: from 20 s, which
// the 6 m maneuver meets with margin); the latest fault sequence in hover (a fault, its
// second action or the link back 1-2 s later) ends at least 3 s before its window opens.
const std::vector<Phase> kPhases = {{"maneuver", -6.0, 24.0, 1.0, 7.0, 20.0},
                                    {"start", -6.0, 24.0, 0.0, 2.0, 20.0},
                                    {"hover", 0.0, 12.0, 2.0, 5.0, 10.0}};

const std::vector<std::string> kLocalKinds = {"kill", "hang", "fail", "kill_both", "restart"};
const std::vector<std::string> kHostKinds = {"link_cut", "host_cut", "host_crash",
                                             "server_kill", "servers_kill", "loss"};

struct Trial {
  std::string phase;
  std::string kind;    // host_cut:NAME for a host cut
  std::string host;    // the cut host (host_cut, link_cut)
  int index = 0;
  double fault_s = 0.0;    // plant-live time of the (first) fault
  double recover_s = kNan;  // CONT / RECOVER / second kill / LINK_UP
  int launch_exit = -1;
  analysis::SwitchResult sw;
  double max_command_gap_ms = kNan;
  double machine_gap_ms = kNan;     // the machine's own longest stall in the same run
  double stall_in_switch_ms = 0.0;  // machine stall time inside [fault, fault + switch]
  double rms_x_err_m = kNan;
  double final_abs_x_m = kNan;
  analysis::Excursion cut;          // host cuts: from the cut to 1 s after the link returned
  double hold_s = 0.0;              // host cuts: time under io_bridge's hover hold
  double safe_s = 0.0;              // and under its open-loop safe command
  double back_under_tracker_ms = kNan;  // link returned -> the plant under the tracker again
  bool standby_discovered_at_end = true;  // server kinds: the restarted standby joined again
  bool all_rejoined = true;  // nothing silent, every expected endpoint discovered at the end
  bool hover_check = false;
  bool converged = false;
  bool expects_primary_back = false;  // the failed primary recovers (hang, fail, cuts, ...)
  double stand_z_min_m = -1.0;        // the stand's vertical travel (io_bridge's sim config;
  double stand_z_max_m = 1.0;         // SimConfig's defaults when absent)
};

bool IsHostCut(const std::string& kind) { return kind.rfind("host_cut:", 0) == 0; }

// The trial's switch expectation: the standby must take over when the primary fails.
bool ExpectsSwitch(const Trial& t) {
  if (IsHostCut(t.kind)) return t.host == "planner_a";
  return t.kind != "server_kill" && t.kind != "servers_kill" && t.kind != "loss";
}

// Every per-trial figure, once: the CSV's columns and the JSON's fields.
struct Field {
  const char* name;
  std::function<Json(const Trial&)> get;
};
Json Finite(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
const std::vector<Field>& Fields() {
  static const std::vector<Field> fields = {
      {"phase", [](const Trial& t) { return Json(t.phase); }},
      {"kind", [](const Trial& t) { return Json(t.kind); }},
      {"trial", [](const Trial& t) { return Json(t.index); }},
      {"fault_s", [](const Trial& t) { return Finite(t.fault_s); }},
      {"launch_exit", [](const Trial& t) { return Json(t.launch_exit); }},
      {"switch_latency_ms", [](const Trial& t) { return Finite(t.sw.latency_ms); }},
      {"before_primary", [](const Trial& t) { return Json(t.sw.before_primary); }},
      {"from_failed_planner", [](const Trial& t) { return Json(t.sw.from_failed_planner); }},
      {"non_owner_samples", [](const Trial& t) { return Json(t.sw.non_owner_samples); }},
      {"owner_changes", [](const Trial& t) { return Json(t.sw.owner_changes); }},
      {"owner_changes_after_recovery",
       [](const Trial& t) { return Json(t.sw.owner_changes_after_recovery); }},
      {"primary_back", [](const Trial& t) { return Json(t.sw.primary_back); }},
      {"max_command_gap_ms", [](const Trial& t) { return Finite(t.max_command_gap_ms); }},
      {"machine_gap_ms", [](const Trial& t) { return Finite(t.machine_gap_ms); }},
      {"stall_in_switch_ms", [](const Trial& t) { return Finite(t.stall_in_switch_ms); }},
      {"rms_x_err_m", [](const Trial& t) { return Finite(t.rms_x_err_m); }},
      {"final_abs_x_m", [](const Trial& t) { return Finite(t.final_abs_x_m); }},
      {"cut_max_dx_m", [](const Trial& t) { return t.cut.samples ? Finite(t.cut.max_dx_m) : Json(nullptr); }},
      {"cut_max_dz_m", [](const Trial& t) { return t.cut.samples ? Finite(t.cut.max_dz_m) : Json(nullptr); }},
      {"cut_max_pitch_deg",
       [](const Trial& t) { return t.cut.samples ? Finite(t.cut.max_pitch_deg) : Json(nullptr); }},
      {"cut_speed_mps",
       [](const Trial& t) { return t.cut.samples ? Finite(t.cut.speed_at_start_mps) : Json(nullptr); }},
      {"cut_pitch_deg",
       [](const Trial& t) { return t.cut.samples ? Finite(t.cut.pitch_at_start_deg) : Json(nullptr); }},
      {"hold_s", [](const Trial& t) { return Finite(t.hold_s); }},
      {"safe_s", [](const Trial& t) { return Finite(t.safe_s); }},
      {"back_under_tracker_ms", [](const Trial& t) { return Finite(t.back_under_tracker_ms); }},
      {"standby_discovered_at_end", [](const Trial& t) { return Json(t.standby_discovered_at_end); }},
      {"all_rejoined", [](const Trial& t) { return Json(t.all_rejoined); }},
      {"hover_check", [](const Trial& t) { return Json(t.hover_check); }},
      {"converged", [](const Trial& t) { return Json(t.converged); }},
  };
  return fields;
}

std::string CsvCell(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
  return v.dump();
}

// A switch latency as printed: "none" when the trial did not switch.
std::string Ms(double v) { return std::isfinite(v) ? harrier::tools::Fmt("%.1f ms", v) : "none"; }

// A machine stall (StallProbe) on the launcher's trace time axis [s].
struct StallInterval {
  double start_s;
  double end_s;
  double gap_ms;
};

double FaultTraceTime(const Json& summary, std::size_t n) {
  const double epoch = NumberOr(summary, "trace_epoch_ns", NAN);
  if (!summary.is_object()) return NAN;
  const auto faults = summary.find("faults");
  if (faults == summary.end() || !faults->is_array() || n >= faults->size()) return NAN;
  return 1e-9 * (NumberOr((*faults)[n], "wall_ns", NAN) - epoch);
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
  bool dry_run = false;
  std::string deployment;  // fly this description across hosts instead of one host
  std::string via;         // netns:PREFIX
  double cut_s = 2.0;
  std::vector<std::string> cut_hosts;  // host_cut: default every host
  double max_cut_excursion_m = 0.1;
  double max_cut_pitch_deg = 5.0;
  double max_maneuver_cut_pitch_deg = 30.0;
};

void AddOptions(CLI::App* app, Options* o) {
  app->add_option("--trials", o->trials, "trials per fault kind and phase")
      ->check(CLI::Range(1, 10000));
  app->add_option("--seed", o->seed, "seed of the fault times");
  app->add_option("--faults", o->kinds, "fault kinds")
      ->delimiter(',')
      ->check(CLI::IsMember({"kill", "hang", "fail", "kill_both", "restart", "link_cut",
                             "host_cut", "host_crash", "server_kill", "servers_kill", "loss"}));
  // A number that must lie in [min, max].
  const auto ranged = [app](const char* name, double* value, const std::string& help, double min,
                            double max) { app->add_option(name, *value, help)->check(CLI::Range(min, max)); };
  ranged("--converged-band", &o->converged_band_m, "final |x error| counted as converged [m]", 0.001, 10.0);
  ranged("--grace-ms", &o->grace_ms,
         "after a fault, commands from the failed planner's last plan within this time are the "
         "switch itself, later ones count as from a failed planner", 0.0, 10000.0);
  app->add_flag("--check", o->check,
                "exit 1 unless every trial flew, switched when its kind expects it (and back "
                "when the primary recovers), converged, passed its hover check, kept its "
                "processes alive and rejoined, let no sample of a dead, hung or failing planner "
                "reach the control law, and through a cut kept the vehicle within the cut "
                "limits, off the stand's ends and off the open-loop safe command (timing and "
                "spurious switches are reported, not checked)");
  app->add_option("--phases", o->phases, "maneuver, start (its first 2 s) and/or hover")
      ->delimiter(',')
      ->check(CLI::IsMember({"maneuver", "start", "hover"}));
  app->add_option("--out", o->out_dir,
                  "output directory (summary.json: non-finite numbers as null)");
  app->add_option("--domain", o->domain, "DDS domain of the runs")->check(CLI::Range(0, 232));
  app->add_option("--deploy-dir", o->deploy_dir,
                  "where the deployed stack (stack.launch.pbtxt) is");
  app->add_flag("--dry-run", o->dry_run,
                "write every trial's launch file or deployment (overlays of the deployed stack) "
                "and fly none");
  app->add_option("--deployment", o->deployment,
                  "fly this deployment description across hosts (kinds link_cut, host_cut, "
                  "host_crash, server_kill, servers_kill, loss)");
  app->add_option("--via", o->via, "with --deployment: netns:PREFIX, the rig of deploy/rig.sh");
  ranged("--cut-s", &o->cut_s, "link_cut and host_cut: how long the link is down [s]", 0.05, 60.0);
  app->add_option("--cut-hosts", o->cut_hosts, "host_cut: the hosts to cut (default: every host)")
      ->delimiter(',');
  // The --check limits of a cut: how far it may move the vehicle, how much pitch it.
  ranged("--max-cut-excursion-m", &o->max_cut_excursion_m,
         "--check: in hover, the farthest a cut may move the vehicle from where it was, in x and "
         "in z [m]", 0.001, 100.0);
  ranged("--max-cut-pitch-deg", &o->max_cut_pitch_deg,
         "--check: in hover, the most a cut may pitch the vehicle off upright [deg]", 0.01, 180.0);
  ranged("--max-maneuver-cut-pitch-deg", &o->max_maneuver_cut_pitch_deg,
         "--check: in the maneuver and start phases, the most a cut may pitch the vehicle off "
         "upright [deg]", 0.01, 180.0);
}

// Where the runs are written and what flies them.
struct Campaign {
  Options options;
  std::string bin;  // the build's bin/, beside this tool
  std::string stack_path;  // deploy/stack.launch.pbtxt, absolute
  config::Deployment deployment;
  std::string deployment_dir;  // where the description's relative paths resolve
};

std::string Absolute(const std::string& dir, const std::string& path) {
  return path.empty() || path[0] == '/' ? path : dir + "/" + path;
}

void WriteText(const google::protobuf::Message& message, const std::string& path) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(message, &text);
  WriteFile(path, text);
}

// What a trial changes in io_bridge's deployed config: the phase's initial state and the
// campaign's seed.
std::string IoBridgeSet(const Campaign& c, const Phase& phase) {
  char text[160];
  std::snprintf(text, sizeof(text), "sim { seed: %u initial_state: [%.17g, 0, %.17g, 0, 0, 0] }",
                c.options.seed, phase.initial_x_m, M_PI / 2);
  return text;
}

void SetHoverCheck(const Phase& phase, config::HoverCheck* check) {
  check->set_check_after_s(phase.check_after_s);
  if (!check->has_max_x_error_m()) check->set_max_x_error_m(0.05);
  if (!check->has_max_theta_error_deg()) check->set_max_theta_error_deg(1.0);
}

// The launch file of one run of `phase` in `dir`: an overlay of the deployed stack with
// `faults`.
void WriteLaunch(const Campaign& c, const Phase& phase, const std::string& dir,
                 const std::vector<config::Fault>& faults) {
  std::filesystem::create_directories(dir);
  config::Launch l;
  l.set_base(c.stack_path);
  config::Process* io = l.add_process();
  io->set_name("io_bridge");
  io->add_set(IoBridgeSet(c, phase));
  l.set_duration_s(phase.duration_s);
  l.set_progress_period_s(5);
  SetHoverCheck(phase, l.mutable_hover_check());
  for (const config::Fault& f : faults) *l.add_fault() = f;
  WriteText(l, dir + "/launch.pbtxt");
}

// The deployment description of one run: the original with `faults`, its relative paths
// resolved against the original's folder.
void WriteDeployment(const Campaign& c, const Phase& phase, const std::string& dir,
                     const std::vector<config::DeploymentFault>& faults) {
  std::filesystem::create_directories(dir);
  config::Deployment d = c.deployment;
  d.set_config_dir(c.deployment_dir);
  for (config::DeployedProcess& p : *d.mutable_process()) {
    if (p.name() == "io_bridge") p.add_set(IoBridgeSet(c, phase));
  }
  d.set_duration_s(phase.duration_s);
  d.clear_mission_change();
  SetHoverCheck(phase, d.mutable_hover_check());
  for (const config::DeploymentFault& f : faults) *d.add_fault() = f;
  WriteText(d, dir + "/deployment.pbtxt");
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
                             "--run-dir", dir + "/run"});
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
  double rms_x_err = NAN;
  double gap_ms = NAN;  // its own longest command gap
};

double RmsX(const std::vector<analysis::TruthRow>& truth) {
  double sum = 0.0;
  for (const analysis::TruthRow& r : truth) sum += r.q[0] * r.q[0];
  return truth.empty() ? NAN : std::sqrt(sum / static_cast<double>(truth.size()));
}

// io_bridge's configuration as the run in `dir` flew it (its file and its sets).
config::IoBridge FlownIoBridge(const std::string& dir) {
  const config::Launch stack = std::filesystem::exists(dir + "/launch.pbtxt")
                                   ? launch::LoadLaunch(dir + "/launch.pbtxt")
                                   : deploy::StackOf(deploy::LoadDeployment(dir + "/deployment.pbtxt"));
  const config::Process* io = launch::FindProcess(stack, "io_bridge");
  const auto flown = io != nullptr ? launch::EffectiveConfig(*io) : nullptr;
  return flown != nullptr ? dynamic_cast<const config::IoBridge&>(*flown) : config::IoBridge();
}

Baseline FlyBaseline(const Campaign& c, const Phase& phase) {
  const std::string dir = c.options.out_dir + "/" + phase.name + "_nofault";
  std::filesystem::remove_all(dir);
  if (c.options.deployment.empty()) {
    WriteLaunch(c, phase, dir, {});
  } else {
    WriteDeployment(c, phase, dir, {});
  }
  double machine_ms = NAN;
  std::vector<StallInterval> stalls;
  const int rc = Fly(c, dir, &machine_ms, &stalls);
  const std::vector<analysis::TruthRow> truth = analysis::ReadTruth(dir + "/truth.csv");
  Baseline base;
  base.rms_x_err = RmsX(truth);
  base.gap_ms = NumberOr(ReadJsonFile(dir + "/summary.json"), "max_command_gap_ms", NAN);
  std::printf(
      "%s: no-fault run exit %d (%s), RMS x error %.4f m, mean |x| over the last 2 s %.4f m, "
      "longest command gap %.1f ms (the machine's own longest stall %.1f ms)\n",
      phase.name.c_str(), rc, rc == 0 ? "hover check passed" : "FAILED", base.rms_x_err,
      analysis::FinalMeanAbsError(truth, 0.0, 2.0), base.gap_ms, machine_ms);
  std::fflush(stdout);
  return base;
}

config::Fault LocalFault(double at_s, const char* process, const char* action) {
  config::Fault f;
  f.set_at_s(at_s);
  f.set_process(process);
  f.set_action(action);
  return f;
}

// The launch-file faults of one trial of `kind`, the first at `at_s`, the second 1 s later.
std::vector<config::Fault> FaultsOf(const std::string& kind, double at_s) {
  const double second = at_s + 1.0;
  if (kind == "kill") return {LocalFault(at_s, "planner_a", "KILL")};
  if (kind == "hang") return {LocalFault(at_s, "planner_a", "STOP"), LocalFault(second, "planner_a", "CONT")};
  if (kind == "fail") {
    return {LocalFault(at_s, "planner_a", "FAIL"), LocalFault(second, "planner_a", "RECOVER")};
  }
  if (kind == "kill_both") {
    return {LocalFault(at_s, "planner_a", "KILL"), LocalFault(second, "planner_b", "KILL")};
  }
  return {LocalFault(at_s, "planner_a", "KILL"), LocalFault(second, "planner_a", "RESTART")};
}

config::DeploymentFault HostFault(double at_s, config::DeploymentFault::Kind kind,
                                  const std::string& host, const std::string& process) {
  config::DeploymentFault f;
  f.set_at_s(at_s);
  f.set_kind(kind);
  if (!host.empty()) f.set_host(host);
  if (!process.empty()) f.set_process(process);
  return f;
}

// The deployment faults of one trial of a cross-host kind, the first at `at_s`.
std::vector<config::DeploymentFault> HostFaultsOf(const Trial& t, double cut_s) {
  using K = config::DeploymentFault;
  const double at = t.fault_s;
  if (t.kind == "link_cut" || IsHostCut(t.kind)) {
    return {HostFault(at, K::LINK_DOWN, t.host, ""), HostFault(at + cut_s, K::LINK_UP, t.host, "")};
  }
  if (t.kind == "host_crash") return {HostFault(at, K::HOST_CRASH, "planner_a", "")};
  if (t.kind == "server_kill") {
    return {HostFault(at, K::KILL, "", "discovery_server_0"), HostFault(at + 1.0, K::KILL, "", "planner_b")};
  }
  if (t.kind == "servers_kill") {
    return {HostFault(at, K::KILL, "", "discovery_server_0"),
            HostFault(at, K::KILL, "", "discovery_server_1"), HostFault(at + 1.0, K::KILL, "", "planner_b")};
  }
  config::DeploymentFault loss;
  loss.set_kind(K::DATA_LOSS);
  loss.set_process("planner_a");
  loss.set_percent(3);
  return {loss};
}

// The switch the trial's kind implies, on the trace time axis.
analysis::SwitchSpec SwitchSpecOf(const Trial& t, const Json& summary, double grace_s,
                                  double cut_s) {
  analysis::SwitchSpec spec;
  spec.grace_s = grace_s;
  spec.expects_switch = ExpectsSwitch(t);
  spec.fault_s = t.kind == "loss" ? 0.0 : FaultTraceTime(summary, 0);
  const std::string& k = t.kind;
  spec.primary_returns = k != "kill" && k != "host_crash" && k != "kill_both";
  const double second = k == "servers_kill" ? FaultTraceTime(summary, 2) : FaultTraceTime(summary, 1);
  if (k == "kill_both") {
    spec.both_fail_s = second;
  } else if (k == "host_crash" || k == "loss" || k == "kill") {
    spec.recover_s = std::numeric_limits<double>::infinity();
  } else if (std::isfinite(second)) {
    spec.recover_s = second;
  } else if (k == "link_cut" || IsHostCut(k)) {
    spec.recover_s = spec.fault_s + cut_s;
  }
  return spec;
}

// Did every process rejoin: nothing silent and every expected endpoint discovered.
bool AllRejoined(const Json& summary) {
  const auto empty = [&](const char* key) {
    const auto it = summary.find(key);
    return it == summary.end() || (it->is_array() && it->empty());
  };
  return summary.is_object() && empty("silent_at_end") && empty("not_discovered_at_end");
}

// Writes the launch file (or deployment) of trial `t` into a directory of its own, emptied
// first: nothing of an earlier campaign there may pass for this trial's flight. Its path.
std::string WriteTrial(const Campaign& c, const Phase& phase, const Trial& t) {
  std::string name = t.kind;
  std::replace(name.begin(), name.end(), ':', '_');
  const std::string dir =
      c.options.out_dir + "/" + phase.name + "_" + name + "_" + std::to_string(t.index);
  std::filesystem::remove_all(dir);
  if (c.options.deployment.empty()) {
    WriteLaunch(c, phase, dir, FaultsOf(t.kind, t.fault_s));
  } else {
    WriteDeployment(c, phase, dir, HostFaultsOf(t, c.options.cut_s));
  }
  return dir;
}

// Flies trial `t` (phase, kind, index and fault time set) and measures it.
void FlyTrial(const Campaign& c, const Phase& phase, Trial* t) {
  const std::string dir = WriteTrial(c, phase, *t);
  std::vector<StallInterval> stalls;
  t->launch_exit = Fly(c, dir, &t->machine_gap_ms, &stalls);
  const Json summary = ReadJsonFile(dir + "/summary.json");
  t->max_command_gap_ms = NumberOr(summary, "max_command_gap_ms", NAN);
  const std::vector<analysis::TruthRow> truth = analysis::ReadTruth(dir + "/truth.csv");
  t->rms_x_err_m = RmsX(truth);
  t->final_abs_x_m = analysis::FinalMeanAbsError(truth, 0.0, 2.0);
  t->converged = std::isfinite(t->final_abs_x_m) && t->final_abs_x_m < c.options.converged_band_m;
  t->hover_check = summary.contains("hover_check") && summary["hover_check"].value("pass", false);
  t->all_rejoined = AllRejoined(summary);
  const analysis::SwitchSpec spec = SwitchSpecOf(*t, summary, 1e-3 * c.options.grace_ms, c.options.cut_s);
  t->recover_s = t->fault_s + (std::isfinite(spec.recover_s) ? spec.recover_s - spec.fault_s : 0.0);
  t->sw = analysis::AnalyseSwitch(analysis::ReadCommands(dir + "/command.csv"), spec);
  t->expects_primary_back = spec.primary_returns;
  const config::IoBridge io = FlownIoBridge(dir);
  if (io.sim().has_z_min_m()) t->stand_z_min_m = io.sim().z_min_m();
  if (io.sim().has_z_max_m()) t->stand_z_max_m = io.sim().z_max_m();
  // A cut of a host the control chain runs on (the plant's, the estimator's, the tracker's):
  // how far the vehicle went and who flew it meanwhile. A planner host's cut is a failover.
  const auto chain_host = [&](const std::string& host) {
    for (const config::DeployedProcess& p : c.deployment.process()) {
      const std::string exe = std::filesystem::path(p.executable()).filename().string();
      if (p.host() == host && (exe == "io_bridge" || exe == "estimator" || exe == "tracker")) return true;
    }
    return false;
  };
  if ((t->kind == "link_cut" || IsHostCut(t->kind)) && chain_host(t->host)) {
    const double up = spec.recover_s;
    t->cut = analysis::ExcursionBetween(truth, spec.fault_s, up + 1.0);
    const std::array<double, 4> under = analysis::TimeUnderGuard(truth, spec.fault_s, up + 1.0);
    t->hold_s = under[static_cast<int>(analysis::Guard::kHold)];
    t->safe_s = under[static_cast<int>(analysis::Guard::kSafe)];
    if (t->hold_s + t->safe_s > 0.0) {
      t->back_under_tracker_ms = 1e3 * (analysis::CommandedAgainAfter(truth, up) - up);
    }
  }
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
  // How much of the switch window the machine spent stalled.
  const double switch_from_s = std::isfinite(spec.both_fail_s) ? spec.both_fail_s : spec.fault_s;
  const double switch_to_s = switch_from_s + 1e-3 * t->sw.latency_ms;
  for (const StallInterval& st : stalls) {
    if (!std::isfinite(switch_to_s)) break;
    t->stall_in_switch_ms +=
        1e3 * std::max(0.0, std::min(st.end_s, switch_to_s) - std::max(st.start_s, switch_from_s));
  }
}

void ReportTrial(const Trial& t, const Baseline& base, std::ofstream* csv) {
  std::string row;
  for (const Field& f : Fields()) row += (row.empty() ? "" : ",") + CsvCell(f.get(t));
  *csv << row << "\n";
  csv->flush();
  std::string cut;
  if (t.cut.samples > 0) {
    cut = harrier::tools::Fmt(", cut at %.2f m/s:", t.cut.speed_at_start_mps) +
          harrier::tools::Fmt(" excursion x %.3f m", t.cut.max_dx_m) +
          harrier::tools::Fmt(" z %.3f m", t.cut.max_dz_m) +
          harrier::tools::Fmt(" pitch %.1f deg", t.cut.max_pitch_deg) +
          harrier::tools::Fmt(", hover hold %.2f s", t.hold_s) +
          (t.safe_s > 0 ? harrier::tools::Fmt(", SAFE COMMAND %.2f s", t.safe_s) : "") +
          ", back under the tracker " + Ms(t.back_under_tracker_ms) + " after the link";
  }
  std::printf(
      "  %s %-18s #%-3d fault at %5.2f s: switch %s (machine stalled %.0f ms of it), max gap "
      "%6.1f ms (machine %5.1f ms), RMS x %.4f m (no fault %.4f), non-owner %d (from a failed "
      "planner %d), owner changes %d (%d after recovery)%s%s%s, hover check %s, %s\n",
      t.phase.c_str(), t.kind.c_str(), t.index, t.fault_s,
      t.sw.before_primary ? "- (before the primary's first plan)" : Ms(t.sw.latency_ms).c_str(),
      t.stall_in_switch_ms, t.max_command_gap_ms, t.machine_gap_ms, t.rms_x_err_m,
      base.rms_x_err, t.sw.non_owner_samples, t.sw.from_failed_planner, t.sw.owner_changes,
      t.sw.owner_changes_after_recovery, cut.c_str(),
      t.standby_discovered_at_end ? "" : ", standby NOT discovered at the end",
      t.all_rejoined ? "" : ", NOT every process rejoined", t.hover_check ? "passed" : "FAILED",
      t.converged ? "converged" : "NOT converged");
  std::fflush(stdout);
}

// "p50 / p99 / max" of the finite values, "none" when there are none.
std::string Spread(const std::vector<double>& values, const char* unit) {
  harrier::services::SampleStats s;
  for (double v : values) {
    if (std::isfinite(v)) s.Add(v);
  }
  if (s.count() == 0) return "none";
  return harrier::tools::Fmt("p50 %.1f", s.Percentile(50)) + harrier::tools::Fmt(" / p99 %.1f", s.Percentile(99)) +
         harrier::tools::Fmt(" / max %.1f ", s.Max()) + unit;
}

// One line over the trials of one fault kind in one phase.
void PrintKindSummary(const std::string& phase, const std::string& kind,
                      const std::vector<Trial>& results, const Baseline& base) {
  std::vector<double> latency, gap, dx, dz, pitch, back;
  int n = 0, before = 0, missing = 0, from_failed = 0, non_owner = 0, converged = 0, hover = 0;
  int rejoined = 0, max_after = 0, primary_back = 0, slow = 0, slow_stalled = 0;
  double max_machine = 0.0, worst_ratio = 0.0;
  for (const Trial& t : results) {
    if (t.phase != phase || t.kind != kind) continue;
    ++n;
    if (t.sw.before_primary) {
      ++before;
    } else if (std::isfinite(t.sw.latency_ms)) {
      latency.push_back(t.sw.latency_ms);
    } else if (ExpectsSwitch(t)) {
      ++missing;
    }
    if (t.sw.latency_ms > 100.0) {
      ++slow;
      slow_stalled += t.stall_in_switch_ms >= 20.0 ? 1 : 0;
    }
    gap.push_back(t.max_command_gap_ms);
    if (std::isfinite(t.machine_gap_ms)) max_machine = std::max(max_machine, t.machine_gap_ms);
    if (t.cut.samples > 0) {
      dx.push_back(100.0 * t.cut.max_dx_m);
      dz.push_back(100.0 * t.cut.max_dz_m);
      pitch.push_back(t.cut.max_pitch_deg);
      back.push_back(t.back_under_tracker_ms);
    }
    if (std::isfinite(t.rms_x_err_m) && base.rms_x_err > 0) {
      worst_ratio = std::max(worst_ratio, t.rms_x_err_m / base.rms_x_err);
    }
    from_failed += t.sw.from_failed_planner;
    non_owner += t.sw.non_owner_samples;
    max_after = std::max(max_after, t.sw.owner_changes_after_recovery);
    primary_back += t.sw.primary_back ? 1 : 0;
    rejoined += t.all_rejoined ? 1 : 0;
    hover += t.hover_check ? 1 : 0;
    converged += t.converged ? 1 : 0;
  }
  std::printf(
      "%s %-18s %d trials: switch %s (%d before the primary's first plan, %d with no switch, %d "
      "over 100 ms, %d of them with >= 20 ms of machine stall inside); longest command gap %s "
      "(no-fault run %.1f ms, machine max %.1f ms); worst RMS x error %.3f x the no-fault run; "
      "samples from a failed planner %d (non-owner %d); at most %d owner changes after recovery; "
      "primary flying again %d/%d",
      phase.c_str(), kind.c_str(), n, Spread(latency, "ms").c_str(), before, missing, slow,
      slow_stalled, Spread(gap, "ms").c_str(), base.gap_ms, max_machine, worst_ratio, from_failed,
      non_owner, max_after, primary_back, n);
  if (!dx.empty()) {
    std::printf("; excursion x %s, z %s, pitch %s; back under the tracker %s",
                Spread(dx, "cm").c_str(), Spread(dz, "cm").c_str(), Spread(pitch, "deg").c_str(),
                Spread(back, "ms").c_str());
  }
  std::printf("; every process rejoined %d/%d; hover check %d/%d; converged %d/%d\n", rejoined, n,
              hover, n, converged, n);
}

struct CheckLimits {
  double max_cut_excursion_m = 0.1;
  double max_cut_pitch_deg = 5.0;
  double max_maneuver_cut_pitch_deg = 30.0;
};

// --check: 1 when a trial did not do what its kind expects.
int CheckTrials(const std::vector<Trial>& results, const CheckLimits& limits) {
  int bad = 0;
  for (const Trial& t : results) {
    const bool servers = t.kind == "server_kill" || t.kind == "servers_kill";
    const bool rejoin_as_expected =
        t.kind == "servers_kill" ? !t.standby_discovered_at_end : t.standby_discovered_at_end;
    // A killed discovery server is never restarted: its host's launcher then ends with 1.
    const bool lost_process = t.launch_exit == 1 && !servers;
    std::vector<std::string> why;
    // harrier_launch: 0 flown and checked, 3 flown with its hover check failed, 1 a process
    // lost; anything else (2 a refused configuration, 127, a signal) flew nothing to judge.
    const bool flown = t.launch_exit == 0 || t.launch_exit == 1 || t.launch_exit == 3;
    if (!flown) {
      why.push_back("the launch failed (exit " + std::to_string(t.launch_exit) + ")");
    }
    if (ExpectsSwitch(t) && !t.sw.before_primary && !std::isfinite(t.sw.latency_ms)) {
      why.push_back("no switch");
    }
    if (t.sw.from_failed_planner > 0) {
      why.push_back(std::to_string(t.sw.from_failed_planner) + " samples from a failed planner");
    }
    if (!t.converged) why.push_back("not converged");
    if (!t.hover_check && !servers) why.push_back("hover check failed");
    if (lost_process) why.push_back("a process was lost (launch exit 1)");
    // Planners rediscovered after another host's cut may take the plan in either order.
    if (ExpectsSwitch(t) && t.sw.owner_changes_after_recovery > 1) {
      why.push_back("flapping after recovery");
    }
    if (ExpectsSwitch(t) && t.expects_primary_back && !t.sw.primary_back) {
      why.push_back("the recovered primary never flew again");
    }
    // The tracker arms the plant only once both planners hold a plan: a fault, however
    // early, finds the primary flying one.
    if (t.sw.before_primary) why.push_back("the primary had flown no plan before the fault");
    if (t.cut.samples > 0) {
      // In hover the vehicle stays where the cut found it; in a maneuver it brakes to a
      // hover upright, inside the stand's travel.
      const bool hover = t.phase == "hover";
      const double excursion = std::max(t.cut.max_dx_m, t.cut.max_dz_m);
      if (hover && !(excursion <= limits.max_cut_excursion_m)) {
        why.push_back(harrier::tools::Fmt("moved %.3f m from where the cut found it", excursion));
      }
      const double pitch_limit = hover ? limits.max_cut_pitch_deg : limits.max_maneuver_cut_pitch_deg;
      if (!(t.cut.max_pitch_deg <= pitch_limit)) {
        why.push_back(harrier::tools::Fmt("pitched %.1f deg", t.cut.max_pitch_deg));
      }
      constexpr double kAtEndM = 0.005;  // the simulated stand stops z at its ends
      if (!(t.cut.z_min_m > t.stand_z_min_m + kAtEndM && t.cut.z_max_m < t.stand_z_max_m - kAtEndM)) {
        why.push_back(harrier::tools::Fmt("reached the stand's end (z %.3f", t.cut.z_min_m) +
                      harrier::tools::Fmt(" .. %.3f m)", t.cut.z_max_m));
      }
    }
    if (t.safe_s > 0.0) {
      why.push_back(harrier::tools::Fmt("%.2f s under the open-loop safe command", t.safe_s));
    }
    if (t.hold_s + t.safe_s > 0.0 && !std::isfinite(t.back_under_tracker_ms)) {
      why.push_back("never under the tracker again");
    }
    if (!rejoin_as_expected) why.push_back("the standby's rejoin");
    if (!t.all_rejoined && !servers) why.push_back("not every process rejoined");
    if (why.empty()) continue;
    std::string text;
    for (const std::string& w : why) text += (text.empty() ? "" : ", ") + w;
    std::printf("FAIL: %s %s #%d (fault at %.2f s): %s\n", t.phase.c_str(), t.kind.c_str(),
                t.index, t.fault_s, text.c_str());
    ++bad;
  }
  return bad > 0 ? 1 : 0;
}

// The no-fault run of `phase`, then every trial of every fault kind (fault times drawn
// from `rng` in that order), then one line per kind.
void RunPhase(const Campaign& c, const Phase& phase, std::mt19937* rng, std::ofstream* csv,
              std::vector<Trial>* results) {
  const Baseline base = c.options.dry_run ? Baseline{} : FlyBaseline(c, phase);
  std::uniform_real_distribution<double> fault_time(phase.fault_min_s, phase.fault_max_s);
  std::vector<std::pair<std::string, std::string>> kinds;  // (kind, host)
  for (const std::string& kind : c.options.kinds) {
    if (kind != "host_cut") {
      kinds.emplace_back(kind, kind == "link_cut" ? "planner_a" : "");
      continue;
    }
    std::vector<std::string> hosts = c.options.cut_hosts;
    if (hosts.empty()) {
      for (const config::Host& h : c.deployment.host()) hosts.push_back(h.name());
    }
    for (const std::string& h : hosts) kinds.emplace_back("host_cut:" + h, h);
  }
  for (const auto& [kind, host] : kinds) {
    for (int i = 0; i < c.options.trials; ++i) {
      Trial t;
      t.phase = phase.name;
      t.kind = kind;
      t.host = host;
      t.index = i;
      t.fault_s = fault_time(*rng);
      if (c.options.dry_run) {
        std::printf("%s\n", WriteTrial(c, phase, t).c_str());
        continue;
      }
      FlyTrial(c, phase, &t);
      ReportTrial(t, base, csv);
      results->push_back(t);
    }
  }
  if (c.options.dry_run) return;
  for (const auto& kind : kinds) PrintKindSummary(phase.name, kind.first, *results, base);
}

Json SummaryJson(const Options& o, const std::vector<Trial>& results) {
  Json trials = Json::array();
  for (const Trial& t : results) {
    Json j = Json::object();
    for (const Field& f : Fields()) j[f.name] = f.get(t);
    trials.push_back(std::move(j));
  }
  return {{"seed", o.seed}, {"cut_s", o.cut_s}, {"trials", std::move(trials)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Harrier: hot standby planner failover and fault campaign"};
  Campaign campaign;
  AddOptions(&app, &campaign.options);
  CLI11_PARSE(app, argc, argv);
  Options& options = campaign.options;
  const std::vector<std::string>& allowed = options.deployment.empty() ? kLocalKinds : kHostKinds;
  if (options.deployment.empty() != options.via.empty()) {
    std::fprintf(stderr, "harrier_failover: --deployment and --via go together\n");
    return 2;
  }
  if (!options.deployment.empty() && app.count("--faults") == 0) {
    options.kinds = {"link_cut", "host_crash"};
  }
  if (!options.deployment.empty() && app.count("--phases") == 0) options.phases = {"maneuver"};
  for (const std::string& kind : options.kinds) {
    if (std::find(allowed.begin(), allowed.end(), kind) == allowed.end()) {
      std::fprintf(stderr, "harrier_failover: fault kind '%s' %s\n", kind.c_str(),
                   options.deployment.empty() ? "needs --deployment and --via"
                                              : "is a single-host kind (drop --deployment)");
      return 2;
    }
  }
  try {
    if (options.deployment.empty()) {
      campaign.stack_path =
          std::filesystem::absolute(options.deploy_dir + "/stack.launch.pbtxt").string();
      launch::LoadLaunch(campaign.stack_path);  // refused here, not in every trial
    } else {
      campaign.deployment = config::LoadConfigOrThrow<config::Deployment>(options.deployment);
      deploy::LoadDeployment(options.deployment);  // refused here, not in every trial
      const std::string own_dir =
          std::filesystem::absolute(options.deployment).parent_path().string();
      campaign.deployment_dir = campaign.deployment.has_config_dir()
                                    ? Absolute(own_dir, campaign.deployment.config_dir())
                                    : own_dir;
      for (const std::string& h : options.cut_hosts) {
        const auto& hosts = campaign.deployment.host();
        if (std::none_of(hosts.begin(), hosts.end(), [&](const config::Host& x) { return x.name() == h; })) {
          std::fprintf(stderr, "harrier_failover: --cut-hosts: no host '%s' in %s\n", h.c_str(),
                       options.deployment.c_str());
          return 2;
        }
      }
    }
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "harrier_failover: %s\n", e.what());
    return 2;
  }

  // A cut longer than 2 s lengthens every flight by as much, so that the hover check's window
  // still opens 3 s after the link returns.
  std::vector<Phase> phases = kPhases;
  for (Phase& p : phases) {
    const double extra = std::max(0.0, options.cut_s - 2.0);
    p.duration_s += extra;
    p.check_after_s += extra;
  }
  std::mt19937 rng(options.seed);
  campaign.bin = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  std::filesystem::create_directories(options.out_dir);
  // The generated configs name each other by absolute path.
  options.out_dir = std::filesystem::absolute(options.out_dir).lexically_normal().string();
  std::vector<Trial> results;
  std::ofstream csv(options.out_dir + "/trials.csv");
  std::string header;
  for (const Field& f : Fields()) header += (header.empty() ? "" : ",") + std::string(f.name);
  csv << header << "\n";
  for (const Phase& phase : phases) {
    if (std::find(options.phases.begin(), options.phases.end(), phase.name) == options.phases.end()) {
      continue;
    }
    RunPhase(campaign, phase, &rng, &csv, &results);
  }
  if (options.dry_run) return 0;
  config::WriteJsonFile(options.out_dir + "/summary.json", SummaryJson(options, results));
  return options.check
             ? CheckTrials(results, {options.max_cut_excursion_m, options.max_cut_pitch_deg,
                                    options.max_maneuver_cut_pitch_deg})
             : 0;
}
