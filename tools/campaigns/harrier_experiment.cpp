// harrier_experiment: reproduces the paper's Figure 8 on the real multi-process stack.
// For each horizon T (and with and without the CLF terminal cost) it writes the process
// configs of one run, flies it with harrier_launch (io_bridge, estimator, one planner,
// tracker) from the 6 m horizontal offset, reads the run's traces and reports the x
// response, the one-second moving average of computation time, rise time (10-90 %),
// settling time (|x error| < 5 cm for good), overshoot, peak inputs, solve time mean and
// p99 and solves per second: summary.json (a number that is not finite, e.g. the settling
// time of a run that never settled, is null), summary.csv, and fig8_x.png /
// fig8_compute.png (gnuplot) in --out.

#include <google/protobuf/text_format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "harrier/services/latency.hpp"
#include "harrier/config/json_file.hpp"
#include "harrier/config/config.hpp"
#include "launch_config.pb.h"
#include "tool_util.hpp"

namespace {

using harrier::tools::Fmt;
using harrier::config::Json;
using harrier::tools::SplitCsv;
using harrier::tools::WriteFile;
using harrier::config::WriteJsonFile;

struct RunSpec {
  double horizon_s;
  bool terminal_cost;
  std::string name;
  std::string dir;
};

struct RunResult {
  RunSpec spec;
  int launch_exit = -1;
  bool flew = false;
  double rise_time_s = NAN;
  double settling_time_s = NAN;  // NAN: never settled
  double overshoot_m = 0.0;
  double max_abs_x_err_end_m = NAN;
  double rms_x_err_m = NAN;
  double peak_fxb_n = 0.0;
  double peak_abs_fzb_n = 0.0;
  double solve_mean_ms = 0.0;
  double solve_p99_ms = 0.0;
  double solves_per_s = 0.0;
  std::size_t trajectories = 0;
  bool diverged = false;
};

RunResult Analyse(const RunSpec& spec, double offset_m, double duration_s, double band_m) {
  RunResult r;
  r.spec = spec;
  std::ifstream truth(spec.dir + "/truth.csv");
  std::string line;
  std::getline(truth, line);  // header
  double t0 = NAN;
  double t10 = NAN, t90 = NAN, last_outside = NAN, sum_sq = 0.0, last_t = 0.0;
  std::size_t n = 0;
  double max_err_end = 0.0;
  std::ofstream response(spec.dir + "/x_response.csv");
  response << "t_s,x_m,z_m,theta_deg,f_xb_n,f_zb_n\n";
  while (std::getline(truth, line)) {
    const auto f = SplitCsv(line);
    if (f.size() < 11 || f[9] != "1") continue;  // only once the plant is live
    const double t = std::stod(f[0]);
    if (std::isnan(t0)) t0 = t;
    const double tl = t - t0;
    const double x = std::stod(f[1]);
    response << tl << "," << f[1] << "," << f[2] << "," << std::stod(f[3]) * 57.29577951308232
             << "," << f[7] << "," << f[8] << "\n";
    const double err = x;  // target at the origin
    const double progress = (x + offset_m) / offset_m;
    if (std::isnan(t10) && progress >= 0.1) t10 = tl;
    if (std::isnan(t90) && progress >= 0.9) t90 = tl;
    if (std::abs(err) >= band_m) last_outside = tl;
    if (tl >= duration_s - 2.0) max_err_end = std::max(max_err_end, std::abs(err));
    r.overshoot_m = std::max(r.overshoot_m, x);
    r.peak_fxb_n = std::max(r.peak_fxb_n, std::stod(f[7]));
    r.peak_abs_fzb_n = std::max(r.peak_abs_fzb_n, std::abs(std::stod(f[8])));
    if (std::abs(x) > 3.0 * offset_m || !std::isfinite(x)) r.diverged = true;
    sum_sq += err * err;
    ++n;
    last_t = tl;
  }
  r.flew = n > 0;
  if (!r.flew) return r;
  r.rise_time_s = t90 - t10;
  r.settling_time_s = (last_t - last_outside > 1.0) ? last_outside : NAN;
  r.max_abs_x_err_end_m = max_err_end;
  r.rms_x_err_m = std::sqrt(sum_sq / static_cast<double>(n));

  std::ifstream traj(spec.dir + "/trajectory.csv");
  std::getline(traj, line);
  harrier::services::SampleStats solve_ms;
  std::vector<std::pair<double, double>> solves;  // (t_live, ms)
  std::string last_plan;  // keep-alive republications repeat (source, t_start): count once
  while (std::getline(traj, line)) {
    const auto f = SplitCsv(line);
    if (f.size() < 5) continue;
    const double t = std::stod(f[0]) - t0;
    if (t < 0) continue;
    if (f[2] + f[1] == last_plan) continue;
    last_plan = f[2] + f[1];
    solve_ms.Add(1e3 * std::stod(f[4]));
    solves.emplace_back(t, 1e3 * std::stod(f[4]));
  }
  r.trajectories = solves.size();
  r.solve_mean_ms = solve_ms.Mean();
  r.solve_p99_ms = solve_ms.Percentile(99);
  r.solves_per_s = last_t > 0 ? static_cast<double>(solves.size()) / last_t : 0.0;
  // One-second moving average of computation time (paper Fig. 8a).
  std::ofstream avg(spec.dir + "/compute_avg.csv");
  avg << "t_s,mean_solve_ms,solves\n";
  for (int k = 1; k <= static_cast<int>(last_t); ++k) {
    double sum = 0.0;
    int count = 0;
    for (const auto& [t, ms] : solves) {
      if (t >= k - 1 && t < k) {
        sum += ms;
        ++count;
      }
    }
    avg << k << "," << (count > 0 ? sum / count : 0.0) << "," << count << "\n";
  }
  return r;
}

bool SettledWithin20s(const RunResult& r) {
  return std::isfinite(r.settling_time_s) && r.settling_time_s <= 20.0;
}

// What flying without the terminal cost did, against the same horizon with it.
std::string TerminalCostEffect(const RunResult& with, const RunResult& without, double band_m) {
  const std::string errors = Fmt("|x err| over the last 2 s %.3f m", without.max_abs_x_err_end_m) +
                             Fmt(", with it %.3f m", with.max_abs_x_err_end_m);
  if (without.diverged && !with.diverged) return "worse: diverged (" + errors + ")";
  if (!SettledWithin20s(with)) {
    // Neither settled: still worse when the error at the end is clearly larger.
    if (without.max_abs_x_err_end_m > 2.0 * with.max_abs_x_err_end_m &&
        without.max_abs_x_err_end_m > band_m) {
      return "worse: " + errors + " (neither settled within 20 s)";
    }
    return "no verdict: neither settled within 20 s (" + errors + ")";
  }
  if (!SettledWithin20s(without)) return "worse: did not settle within 20 s (" + errors + ")";
  const double slower_s = without.settling_time_s - with.settling_time_s;
  if (slower_s > 5.0) return Fmt("worse: settled %.1f s later", slower_s);
  if (slower_s < -5.0) return Fmt("better: settled %.1f s sooner", -slower_s);
  return Fmt("no measurable difference: settled at %.1f s", without.settling_time_s) +
         Fmt(", with it at %.1f s", with.settling_time_s);
}

struct Options {
  std::string out_dir = "fig8";
  // The paper's Fig. 8 horizons plus its shortest, 1 s: in this loop the CLF's effect shows
  // there (docs/ntg.md, "Without the terminal cost").
  std::vector<double> horizons = {1.0, 1.5, 2.0, 3.0, 4.0, 6.0};
  std::string terminal = "both";
  double duration_s = 30.0;
  double offset_m = 6.0;
  int breakpoints = 16;
  double clf_gamma = 0.075;
  double max_rate_hz = 100.0;
  int domain = 150;
  std::string deploy_dir = HARRIER_DEPLOY_DIR;
  bool require_converged = false;
  double settle_band_m = 0.05;
  bool real_time_iterations = false;
  bool dry_run = false;
};

void AddOptions(CLI::App* app, Options* o) {
  app->add_option("--out", o->out_dir,
                  "output directory (summary.json: non-finite numbers as null)");
  app->add_option("--settle-band", o->settle_band_m, "|x error| band of the settling time [m]")
      ->check(CLI::Range(0.001, 10.0));
  app->add_flag("--require-converged", o->require_converged,
                "exit 1 unless every run with the terminal cost settles (|x error| inside "
                "--settle-band) within 20 s with inputs within the actuator limits (for ctest)");
  app->add_option("--horizons", o->horizons, "horizons T [s]")->delimiter(',');
  app->add_option("--terminal-cost", o->terminal, "on, off or both")
      ->check(CLI::IsMember({"on", "off", "both"}));
  app->add_option("--duration", o->duration_s, "flight time per run [s]")
      ->check(CLI::Range(5.0, 600.0));
  app->add_option("--offset", o->offset_m, "initial horizontal offset [m]")
      ->check(CLI::Range(0.1, 20.0));
  app->add_option("--breakpoints", o->breakpoints, "breakpoints per horizon")
      ->check(CLI::Range(2, 200));
  app->add_option("--clf-gamma", o->clf_gamma, "CLF scale gamma (paper: 0.075)")
      ->check(CLI::Range(0.0, 100.0));
  app->add_option("--domain", o->domain, "DDS domain of the runs")->check(CLI::Range(0, 232));
  app->add_option("--max-rate", o->max_rate_hz, "planner solves per second at most")
      ->check(CLI::Range(1.0, 1000.0));
  app->add_option("--deploy-dir", o->deploy_dir,
                  "where the deployed stack (stack.launch.pbtxt) is");
  app->add_flag("--dry-run", o->dry_run,
                "write each run's launch file (an overlay of the deployed stack) and fly none");
  app->add_flag("--real-time-iterations", o->real_time_iterations,
                "the planner makes one real-time iteration per estimate (real_time_iterations) "
                "in place of full solves capped by --max-rate");
}

std::vector<RunSpec> Specs(const Options& o) {
  std::vector<RunSpec> specs;
  for (double T : o.horizons) {
    for (bool clf : {true, false}) {
      if ((o.terminal == "on" && !clf) || (o.terminal == "off" && clf)) continue;
      RunSpec s{T, clf, Fmt("T%.1f", T) + (clf ? "_clf" : "_noclf"), ""};
      s.dir = o.out_dir + "/" + s.name;
      specs.push_back(s);
    }
  }
  return specs;
}

void WriteText(const google::protobuf::Message& message, const std::string& path) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(message, &text);
  WriteFile(path, text);
}

// "sim { initial_state: [x, 0, pi/2, 0, 0, 0] }": io_bridge's start `offset_m` to the left.
std::string InitialStateSet(double x_m) {
  return Fmt("sim { initial_state: [%.17g, 0, ", x_m) + Fmt("%.17g, 0, 0, 0] }", M_PI / 2);
}

// The launch file of one run, in spec.dir: an overlay of the deployed stack
// (deploy/stack.launch.pbtxt) with one planner (its solve times are the figure), changed
// only in what the experiment varies, each change a `set`.
void WriteRunConfigs(const RunSpec& s, const Options& o) {
  namespace config = harrier::config;
  std::filesystem::create_directories(s.dir);
  config::Launch run;
  run.set_base(std::filesystem::absolute(o.deploy_dir + "/stack.launch.pbtxt").string());
  run.add_remove_process("planner_b");
  config::Process* io = run.add_process();
  io->set_name("io_bridge");
  io->add_set(InitialStateSet(-o.offset_m));
  config::Process* planner = run.add_process();
  planner->set_name("planner_a");
  planner->add_set(Fmt("horizon_s: %.17g", s.horizon_s) +
                   " num_breakpoints: " + std::to_string(o.breakpoints) +
                   Fmt(" clf_gamma: %.17g", o.clf_gamma) +
                   " terminal_cost: " + (s.terminal_cost ? "true" : "false") +
                   Fmt(" max_rate_hz: %.17g", o.max_rate_hz));
  if (o.real_time_iterations) planner->add_set("real_time_iterations: true");
  config::Process* tracker = run.add_process();
  tracker->set_name("tracker");
  tracker->add_set("min_ready_planners: 1");
  run.set_duration_s(o.duration_s);
  run.set_progress_period_s(5);
  WriteText(run, s.dir + "/launch.pbtxt");
}

// Flies one run with harrier_launch and analyses its traces.
RunResult FlyRun(const RunSpec& s, const Options& o, const std::string& bin) {
  WriteRunConfigs(s, o);
  std::printf("run %-12s ...", s.name.c_str());
  std::fflush(stdout);
  const int rc =
      harrier::tools::RunAndWait({bin + "/harrier_launch", "--config", s.dir + "/launch.pbtxt",
                                  "--domain", std::to_string(o.domain), "--trace", s.dir + "/",
                                  "--summary-json", s.dir + "/launch_summary.json"},
                                 s.dir + "/launch.log");
  RunResult r = Analyse(s, o.offset_m, o.duration_s, o.settle_band_m);
  r.launch_exit = rc;
  std::printf(
      " exit %d, rise %.2f s, settling %s s, overshoot %.3f m, |x err| last 2 s %.4f m, "
      "solve mean %.2f ms p99 %.2f ms, %.1f solves/s\n",
      rc, r.rise_time_s,
      std::isfinite(r.settling_time_s) ? Fmt("%.2f", r.settling_time_s).c_str() : "never",
      r.overshoot_m, r.max_abs_x_err_end_m, r.solve_mean_ms, r.solve_p99_ms, r.solves_per_s);
  return r;
}

void WriteSummaryCsv(const std::string& path, const std::vector<RunResult>& results) {
  std::ofstream csv(path);
  csv << "run,horizon_s,terminal_cost,launch_exit,rise_time_s,settling_time_s,overshoot_m,"
         "max_abs_x_err_last2s_m,rms_x_err_m,peak_fxb_n,peak_abs_fzb_n,solve_mean_ms,"
         "solve_p99_ms,solves_per_s,converged_within_20s,diverged\n";
  for (const RunResult& r : results) {
    csv << r.spec.name << "," << r.spec.horizon_s << "," << (r.spec.terminal_cost ? 1 : 0) << ","
        << r.launch_exit << "," << r.rise_time_s << "," << r.settling_time_s << "," << r.overshoot_m
        << "," << r.max_abs_x_err_end_m << "," << r.rms_x_err_m << "," << r.peak_fxb_n << ","
        << r.peak_abs_fzb_n << "," << r.solve_mean_ms << "," << r.solve_p99_ms << ","
        << r.solves_per_s << "," << (SettledWithin20s(r) ? 1 : 0) << "," << (r.diverged ? 1 : 0)
        << "\n";
  }
}

// Per horizon flown both ways, what leaving the terminal cost out did; printed as found.
Json TerminalCostEffects(const std::vector<RunResult>& results, double band_m) {
  Json effects = Json::array();
  for (const RunResult& on : results) {
    if (!on.spec.terminal_cost) continue;
    for (const RunResult& off : results) {
      if (off.spec.terminal_cost || off.spec.horizon_s != on.spec.horizon_s) continue;
      const std::string verdict = TerminalCostEffect(on, off, band_m);
      std::printf("T = %.1f s without the terminal cost: %s\n", on.spec.horizon_s, verdict.c_str());
      effects.push_back({{"horizon_s", on.spec.horizon_s}, {"verdict", verdict}});
    }
  }
  return effects;
}

Json SummaryJson(const Options& o, const std::vector<RunResult>& results, Json effects) {
  Json runs = Json::array();
  for (const RunResult& r : results) {
    runs.push_back({{"settle_band_m", o.settle_band_m},
                    {"run", r.spec.name},
                    {"horizon_s", r.spec.horizon_s},
                    {"terminal_cost", r.spec.terminal_cost},
                    {"launch_exit", r.launch_exit},
                    {"rise_time_s", r.rise_time_s},
                    {"settling_time_s", r.settling_time_s},
                    {"overshoot_m", r.overshoot_m},
                    {"max_abs_x_err_last2s_m", r.max_abs_x_err_end_m},
                    {"rms_x_err_m", r.rms_x_err_m},
                    {"peak_fxb_n", r.peak_fxb_n},
                    {"peak_abs_fzb_n", r.peak_abs_fzb_n},
                    {"solve_mean_ms", r.solve_mean_ms},
                    {"solve_p99_ms", r.solve_p99_ms},
                    {"solves_per_s", r.solves_per_s},
                    {"converged_within_20s", SettledWithin20s(r)},
                    {"diverged", r.diverged}});
  }
  return {{"offset_m", o.offset_m},
          {"real_time_iterations", o.real_time_iterations},
          {"duration_s", o.duration_s},
          {"breakpoints", o.breakpoints},
          {"clf_gamma", o.clf_gamma},
          {"paper_rise_time_s", "8-9"},
          {"runs", std::move(runs)},
          {"terminal_cost_effect", std::move(effects)}};
}

// Plots (paper Fig. 8a, 8b), when gnuplot is installed.
void Plot(const Options& o, const std::vector<RunResult>& results) {
  const std::string& out_dir = o.out_dir;
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
    std::fprintf(stderr, "gnuplot not installed: no PNG plots (data in %s)\n", out_dir.c_str());
    return;
  }
  std::string plot_x = "set terminal pngcairo size 1000,600\nset output '" + out_dir +
                       "/fig8_x.png'\nset datafile separator ','\nset key bottom right\n"
                       "set termoption noenhanced\nset yrange [" +
                       Fmt("%.1f", -1.5 * o.offset_m) + ":" + Fmt("%.1f", 1.5 * o.offset_m) +
                       "]\nset grid\n"
                       "set xlabel 'time [s]'\nset ylabel 'x [m]'\nset title 'x response to a " +
                       Fmt("%.0f", o.offset_m) + " m offset'\nplot ";
  std::string plot_c =
      "set terminal pngcairo size 1000,600\nset output '" + out_dir +
      "/fig8_compute.png'\nset datafile separator ','\nset key top right\n"
      "set termoption noenhanced\nset grid\n"
      "set xlabel 'time [s]'\nset ylabel 'mean solve time over the last second [ms]'\n"
      "set title 'computation time (1 s moving average)'\nplot ";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const std::string& d = results[i].spec.dir;
    const std::string title = results[i].spec.name;
    plot_x += std::string(i ? ", " : "") + "'" + d +
              "/x_response.csv' using 1:2 every ::1 with lines title '" + title + "'";
    plot_c += std::string(i ? ", " : "") + "'" + d +
              "/compute_avg.csv' using 1:2 every ::1 with linespoints title '" + title + "'";
  }
  WriteFile(out_dir + "/fig8.gp", plot_x + "\n" + plot_c + "\n");
  if (std::system(("gnuplot '" + out_dir + "/fig8.gp'").c_str()) != 0) {
    std::fprintf(stderr, "gnuplot failed: see %s/fig8.gp\n", out_dir.c_str());
  }
}

// --require-converged: 1 at the first run with the terminal cost that did not settle within
// 20 s inside the actuator limits of the sim (io_bridge defaults: F_Xb in [0, 12] N,
// |F_Zb| <= 4 N) or whose launcher failed.
int CheckConverged(const std::vector<RunResult>& results) {
  for (const RunResult& r : results) {
    const bool converged = SettledWithin20s(r);
    const bool within_limits = r.peak_fxb_n <= 12.0 + 1e-9 && r.peak_abs_fzb_n <= 4.0 + 1e-9;
    if (r.spec.terminal_cost && (!converged || !within_limits || r.launch_exit == 1)) {
      std::printf("FAIL: %s did not settle within 20 s inside the limits\n", r.spec.name.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Harrier: the paper's Figure 8 experiment on the multi-process stack"};
  Options options;
  AddOptions(&app, &options);
  CLI11_PARSE(app, argc, argv);

  const std::vector<RunSpec> specs = Specs(options);
  std::filesystem::create_directories(options.out_dir);
  const std::string bin = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  if (options.dry_run) {
    for (const RunSpec& s : specs) {
      WriteRunConfigs(s, options);
      std::printf("%s/launch.pbtxt\n", s.dir.c_str());
    }
    return 0;
  }
  std::vector<RunResult> results;
  for (const RunSpec& s : specs) results.push_back(FlyRun(s, options, bin));

  WriteSummaryCsv(options.out_dir + "/summary.csv", results);
  WriteJsonFile(options.out_dir + "/summary.json",
                SummaryJson(options, results, TerminalCostEffects(results, options.settle_band_m)));
  Plot(options, results);
  std::printf("summary: %s/summary.json, %s/summary.csv\n", options.out_dir.c_str(),
              options.out_dir.c_str());
  return options.require_converged ? CheckConverged(results) : 0;
}
