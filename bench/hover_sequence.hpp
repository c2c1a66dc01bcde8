#pragma once
// Shared by ntg_bench.cpp and collocation_bench.cpp, so that NTG and the IPOPT comparator
// are timed on exactly the same states: the closed-loop sequence of the 6 m offset (NTG
// planner, the plant following its feedforward for 50 ms per solve), and the counters.
//
// The benchmarks read the sequence from a stored file (bench/data/hover_sequence_6m.csv,
// written by harrier_hover_sequence), not from a planner run: a generated sequence depends
// on the solver under test (after its first fold, docs/ntg.md), so two solvers, or two
// versions of one, would be timed on different states.
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/integrator.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::planner::bench {

struct Sample {
  double t;
  model::StateVector x;
  model::InputVector u;
};

inline model::StateVector Hover(double x) { return model::DuctedFan::HoverState(x, 0.0); }

/// The input applied to the plant at time t into a plan: by default its feedforward;
/// harrier_hover_chain --tracked passes the tracker's 2-DOF law on the true state.
using Feedback = std::function<model::InputVector(const model::StateVector& x, const model::DesiredPoint& d)>;

inline std::vector<Sample> HoverSequence(const HoverMpcConfig& cfg, int n, const Feedback& feedback = {}) {
  HoverMpc planner(cfg);
  const model::DuctedFan plant(cfg.params);
  std::vector<Sample> seq;
  Sample s{0.0, Hover(-6.0), plant.HoverInput()};
  for (int k = 0; k < n; ++k) {
    seq.push_back(s);
    const PlannerSolution sol = planner.Solve(s.t, s.x, s.u, {});
    // A failed solve may return no trajectory: the plant then holds the last input.
    const bool have = !sol.trajectory.outputs.empty();
    for (int m = 0; m < 50; ++m) {
      model::InputVector u = s.u;
      if (have && feedback) {
        u = feedback(s.x, model::EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3));
      } else if (have) {
        u = model::EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3 + 5e-4).input;
      }
      s.x = model::Rk4Step(plant, s.x, u, 1e-3);
    }
    if (have) s.u = model::EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, 0.05).input;
    s.t += 0.05;
  }
  return seq;
}

/// The sizing a stored sequence belongs to, e.g. "T3_bp11_l4" (horizon, breakpoints,
/// spline intervals: what changes the planner's plans).
inline std::string SequenceKey(const HoverMpcConfig& cfg) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "T%g_bp%d_l%d", cfg.horizon_s, cfg.num_breakpoints, cfg.spline.intervals);
  return buf;
}

inline constexpr const char* kSequenceHeader =
    "key,k,t_s,x_m,z_m,theta_rad,xdot_m_s,zdot_m_s,thetadot_rad_s,fxb_n,fzb_n";

/// The sizings the benchmarks time, each with its own stored sequence (40 states): the
/// paper's horizons at 11 breakpoints, and the planner process's 16-breakpoint sizings at
/// T = 3 s (8 and 12 coefficients per output). Stored from the NTG solve alone (no
/// Lyapunov check), the plant following each plan's feedforward.
inline std::vector<HoverMpcConfig> StoredSizings() {
  std::vector<HoverMpcConfig> out;
  for (const double t : {1.5, 2.0, 3.0, 4.0, 6.0}) {
    HoverMpcConfig cfg;
    cfg.horizon_s = t;
    out.push_back(cfg);
  }
  for (const int intervals : {4, 8}) {
    HoverMpcConfig cfg;
    cfg.horizon_s = 3.0;
    cfg.num_breakpoints = 16;
    cfg.spline.intervals = intervals;
    out.push_back(cfg);
  }
  for (HoverMpcConfig& cfg : out) cfg.cold_check_ratio = 0.0;
  return out;
}
inline constexpr int kSequenceLength = 40;

/// The stored file: $HARRIER_HOVER_SEQUENCE if set, else the source tree's copy.
inline std::string DefaultSequencePath() {
  if (const char* env = std::getenv("HARRIER_HOVER_SEQUENCE"); env != nullptr && *env != '\0') return env;
  return HARRIER_BENCH_DATA_DIR "/hover_sequence_6m.csv";
}

/// Appends seq as rows of key (17 significant digits: the states read back bit for bit).
inline void WriteHoverSequence(std::FILE* f, const std::string& key, const std::vector<Sample>& seq) {
  for (size_t k = 0; k < seq.size(); ++k) {
    const Sample& s = seq[k];
    std::fprintf(f, "%s,%zu,%.17g", key.c_str(), k, s.t);
    for (int i = 0; i < 6; ++i) std::fprintf(f, ",%.17g", s.x(i));
    std::fprintf(f, ",%.17g,%.17g\n", s.u(0), s.u(1));
  }
}

/// The rows of key in the file at path, in order. On any error (no file, wrong header, a
/// malformed or non-finite field, k not 0, 1, 2, ..., no rows for key) returns an empty
/// vector and says what and where in *error.
inline std::vector<Sample> LoadHoverSequence(const std::string& path, const std::string& key,
                                             std::string* error) {
  std::ifstream in(path);
  auto fail = [&](int line, const std::string& what) {
    *error = path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + what;
    return std::vector<Sample>{};
  };
  if (!in) return fail(0, "cannot open (regenerate it with harrier_hover_sequence --out FILE)");
  std::string text;
  if (!std::getline(in, text) || text != kSequenceHeader) {
    return fail(1, std::string("header is not \"") + kSequenceHeader + "\"");
  }
  std::vector<Sample> seq;
  for (int line = 2; std::getline(in, text); ++line) {
    if (text.empty()) continue;
    std::stringstream row(text);
    std::string field;
    std::getline(row, field, ',');
    if (field != key) continue;
    double v[10];
    int n = 0;
    while (std::getline(row, field, ',')) {
      if (n == 10) return fail(line, "more than 11 fields");
      char* end = nullptr;
      errno = 0;
      v[n] = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v[n])) {
        return fail(line, "field " + std::to_string(n + 2) + " \"" + field + "\" is not a finite number");
      }
      ++n;
    }
    if (n != 10) return fail(line, "expected 11 fields, found " + std::to_string(n + 1));
    if (v[0] != static_cast<double>(seq.size())) {
      char k[32];
      std::snprintf(k, sizeof k, "%g", v[0]);
      return fail(line, std::string("k = ") + k + " out of order: expected " + std::to_string(seq.size()));
    }
    Sample s;
    s.t = v[1];
    for (int i = 0; i < 6; ++i) s.x(i) = v[2 + i];
    s.u << v[8], v[9];
    seq.push_back(s);
  }
  if (seq.empty()) return fail(0, "no rows for " + key + " (regenerate it with harrier_hover_sequence --out FILE)");
  return seq;
}

/// The stored sequence of cfg's sizing for a benchmark; on error the benchmark is skipped
/// with the loader's message, and the result is empty.
inline std::vector<Sample> StoredSequence(benchmark::State& state, const HoverMpcConfig& cfg) {
  std::string error;  // SkipWithError copies it
  std::vector<Sample> seq = LoadHoverSequence(DefaultSequencePath(), SequenceKey(cfg), &error);
  if (seq.empty()) state.SkipWithError(error.c_str());
  return seq;
}

/// This thread's CPU time [us]. Beside the wall time it separates the solver's own tail
/// from time the thread spent descheduled (a 2-core VM can stall threads for ~100 ms at p99).
inline double ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

/// Per-solve times [us]: wall (the solver's own solve_time_s) and this thread's CPU; and,
/// where the solver reports them, its outer iterations (SQP iterations plus any fallback's
/// AL rounds). Iterations do not depend on the machine's load: on a 2-core VM, whose stalls
/// reach the time tails, they are what compares two solver versions.
struct Times {
  std::vector<double> wall_us;
  std::vector<double> cpu_us;
  std::vector<double> iterations;
  void Add(double wall, double cpu) {
    wall_us.push_back(wall);
    cpu_us.push_back(cpu);
  }
  void Add(double wall, double cpu, int outer_iterations) {
    Add(wall, cpu);
    iterations.push_back(outer_iterations);
  }
};

inline double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];  // nearest rank
}

/// median_us, p99_us (wall), cpu_median_us, cpu_p99_us, converged_frac and solves; with
/// iterations, outer_its_median, outer_its_max and slow_frac (the fraction of solves over
/// 15 outer iterations: about 1 ms at 60-70 us an iteration).
inline void Report(benchmark::State& state, const Times& t, int ok) {
  if (t.wall_us.empty()) return;
  state.counters["median_us"] = Quantile(t.wall_us, 0.5);
  state.counters["p99_us"] = Quantile(t.wall_us, 0.99);
  state.counters["cpu_median_us"] = Quantile(t.cpu_us, 0.5);
  state.counters["cpu_p99_us"] = Quantile(t.cpu_us, 0.99);
  state.counters["converged_frac"] = static_cast<double>(ok) / t.wall_us.size();
  state.counters["solves"] = static_cast<double>(t.wall_us.size());
  if (!t.iterations.empty()) {
    state.counters["outer_its_median"] = Quantile(t.iterations, 0.5);
    state.counters["outer_its_max"] = *std::max_element(t.iterations.begin(), t.iterations.end());
    state.counters["slow_frac"] =
        static_cast<double>(std::count_if(t.iterations.begin(), t.iterations.end(), [](double i) { return i > 15; })) /
        t.iterations.size();
  }
}

}  // namespace harrier::planner::bench
