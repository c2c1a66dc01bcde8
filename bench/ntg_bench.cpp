// NTG timing: the paper's hover MPC (6 m offset, T in {1.5, 2, 3, 4, 6} s) cold, warm and
// by real-time iterations, and the minimum-time problem cold and warm (the user-written
// problem is in user_problem_bench.cpp). Per-solve wall times are collected and
// reported as counters median_us / p99_us (wall), cpu_median_us / cpu_p99_us (thread CPU) and
// converged_frac (one core: taskset -c 1).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "harrier/examples/min_time.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/hover_mpc.hpp"
#include "hover_sequence.hpp"

namespace harrier::planner {
namespace {

using bench::Report;
using bench::Sample;

// Times the planner over the 6 m sequence. Cold: reset before every solve. Warm: each pass
// of the sequence starts with an untimed solve at the 6 m offset to prime the warm start.
void TimeSequence(benchmark::State& state, const HoverMpcConfig& cfg, bool warm) {
  const std::vector<Sample> seq = bench::StoredSequence(state, cfg);
  if (seq.empty()) return;
  HoverMpc planner(cfg);
  bench::Times times;
  int ok = 0;
  double cost = 0.0;
  size_t k = 0;
  for (auto _ : state) {
    const Sample& s = seq[k % seq.size()];
    if (!warm) planner.Reset();
    if (warm && k % seq.size() == 0) {
      planner.Reset();
      state.PauseTiming();
      planner.Solve(s.t, s.x, s.u, {});
      state.ResumeTiming();
      ++k;
      continue;
    }
    const double cpu0 = bench::ThreadCpuUs();
    const PlannerSolution sol = planner.Solve(s.t, s.x, s.u, {});
    times.Add(1e6 * sol.solve_time_s, bench::ThreadCpuUs() - cpu0, sol.outer_iterations);
    ok += sol.ok() ? 1 : 0;
    cost += sol.ok() ? sol.cost : 0.0;
    ++k;
  }
  Report(state, times, ok);
  state.counters["cost_mean"] = cost / std::max(ok, 1);  // over the converged solves
}

// The NTG solve alone (check = 0) and the planner's Solve() with its Lyapunov check
// (check = 1: sometimes a second, cold solve; hover_mpc.hpp). gn = 1 (the default):
// Gauss-Newton on iterations whose second-order model is indefinite; gn = 0: eigenvalue
// clip (docs/ntg.md).
void BM_HoverMpc(benchmark::State& state) {
  HoverMpcConfig cfg;
  cfg.horizon_s = state.range(0) / 10.0;
  cfg.solver.sqp_indefinite_gauss_newton = state.range(2) != 0;
  if (state.range(3) == 0) cfg.cold_check_ratio = 0.0;
  TimeSequence(state, cfg, state.range(1) != 0);
}
BENCHMARK(BM_HoverMpc)
    ->ArgsProduct({{15, 20, 30, 40, 60}, {0, 1}, {1}, {0}})
    ->ArgsProduct({{15, 20, 30, 40, 60}, {1}, {1}, {1}})
    ->ArgsProduct({{15, 20, 30, 40, 60}, {1}, {0}, {0}})
    ->ArgNames({"T_ds", "warm", "gn", "check"})
    ->Iterations(400)
    ->Unit(benchmark::kMicrosecond);

// The planner process's sizing (deploy/planner_*.pbtxt, T = 3 s) for the paper's Fig. 8
// experiment: 16 breakpoints with 8 (square, docs/ntg.md) or 12 coefficients per output
// (order 5, multiplicity 4, 4 or 8 intervals), warm started.
void BM_HoverMpc16(benchmark::State& state) {
  HoverMpcConfig cfg;
  cfg.horizon_s = 3.0;
  cfg.num_breakpoints = static_cast<int>(state.range(0));
  cfg.spline.intervals = static_cast<int>(state.range(1));
  TimeSequence(state, cfg, /*warm=*/true);
}
BENCHMARK(BM_HoverMpc16)
    ->Args({16, 4})
    ->Args({16, 8})
    ->ArgNames({"breakpoints", "intervals"})
    ->Iterations(400)
    ->Unit(benchmark::kMicrosecond);

// Real-time iterations (HoverMpc::SolveRealTime, then PrepareRealTime for the next stored
// state) on the stored states, 50 ms apart (a plan every 5 ms moves the state 10x less):
// feedback_* the feedback phase, prepare_* the preparation, real_time_frac the estimates
// that got a single iteration, fallback_* the others' full solves.
void BM_HoverRti(benchmark::State& state) {
  HoverMpcConfig cfg;
  cfg.horizon_s = state.range(0) / 10.0;
  if (state.range(1) != 0) {  // the deployed sizing
    cfg.num_breakpoints = 16;
    cfg.spline.intervals = 8;
  }
  if (state.range(1) == 2) {  // and the deployed bounds (deploy/planner.pbtxt)
    cfg.intermediate_points = 3;
    cfg.max_z_excursion_m = 0.7;
    cfg.fzb_min_n = -3.0;
    cfg.fzb_max_n = 3.0;
  }
  cfg.cold_check_ratio = 0.0;
  const std::vector<Sample> seq = bench::StoredSequence(state, cfg);
  if (seq.empty()) return;
  HoverMpc planner(cfg);
  bench::Times feedback, fallback, prepare;
  int ok = 0;
  int real_time = 0;
  size_t k = 0;
  for (auto _ : state) {
    const Sample& s = seq[k % seq.size()];
    if (k % seq.size() == 0) {  // each pass starts from a converged plan at the 6 m offset
      state.PauseTiming();
      planner.Reset();
      planner.Solve(s.t, s.x, s.u, {});
      planner.PrepareRealTime(seq[1].t);
      state.ResumeTiming();
      ++k;
      continue;
    }
    double cpu0 = bench::ThreadCpuUs();
    auto t0 = std::chrono::steady_clock::now();
    const PlannerSolution sol = planner.SolveRealTime(s.t, s.x, s.u, {});
    (sol.real_time ? feedback : fallback)
        .Add(1e-3 * std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count(),
             bench::ThreadCpuUs() - cpu0);
    ok += sol.ok() ? 1 : 0;
    real_time += sol.real_time && sol.ok() ? 1 : 0;
    const double t_next = seq[(k + 1) % seq.size()].t;
    if (t_next > s.t) {
      cpu0 = bench::ThreadCpuUs();
      t0 = std::chrono::steady_clock::now();
      const auto prep = planner.PrepareRealTime(t_next);
      prepare.Add(1e-3 * std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count(),
                  bench::ThreadCpuUs() - cpu0);
      benchmark::DoNotOptimize(prep);
    }
    ++k;
  }
  const size_t estimates = feedback.wall_us.size() + fallback.wall_us.size();
  auto quantiles = [&](const char* prefix, const bench::Times& t) {
    if (t.wall_us.empty()) return;
    state.counters[std::string(prefix) + "median_us"] = bench::Quantile(t.wall_us, 0.5);
    state.counters[std::string(prefix) + "p99_us"] = bench::Quantile(t.wall_us, 0.99);
    state.counters[std::string(prefix) + "cpu_median_us"] = bench::Quantile(t.cpu_us, 0.5);
    state.counters[std::string(prefix) + "cpu_p99_us"] = bench::Quantile(t.cpu_us, 0.99);
  };
  quantiles("feedback_", feedback);
  quantiles("fallback_", fallback);
  quantiles("prepare_", prepare);
  state.counters["converged_frac"] = static_cast<double>(ok) / std::max<size_t>(estimates, 1);
  state.counters["real_time_frac"] = static_cast<double>(real_time) / std::max<size_t>(estimates, 1);
}
BENCHMARK(BM_HoverRti)
    ->ArgsProduct({{15, 20, 30, 40, 60}, {0}})
    ->Args({30, 1})
    ->Args({30, 2})
    ->ArgNames({"T_ds", "deployed"})
    ->Iterations(400)
    ->Unit(benchmark::kMicrosecond);

void BM_MinTime(benchmark::State& state) {
  const bool warm = state.range(0) != 0;
  examples::MinTimeConfig cfg;
  ntg::NtgSolver solver(examples::MakeMinTimeProblem(cfg));
  solver.SetGuess(examples::MinTimeLinearGuess(cfg));
  solver.Solve();
  const model::SplineTrajectory base = solver.CurrentTrajectory();
  bench::Times times;
  int ok = 0;
  double horizon = 0.0;
  int k = 0;
  for (auto _ : state) {
    // Goal alternates between xf and xf + 10 cm (warm: from the previous solution).
    const double xf = cfg.xf_m + ((k++ % 2) ? 0.1 : 0.0);
    solver.SetFinalValues(0, {xf, 0, 0});
    if (!warm) {
      solver.ResetMultipliers();
      solver.SetHorizon(cfg.horizon_guess_s);
      solver.SetGuess(examples::MinTimeLinearGuess(cfg));
    }
    const double cpu0 = bench::ThreadCpuUs();
    const ntg::NtgResult r = solver.Solve();
    times.Add(1e6 * r.solve_time_s, bench::ThreadCpuUs() - cpu0, r.outer_iterations);
    ok += r.ok() ? 1 : 0;
    horizon += r.ok() ? r.horizon_s : 0.0;
  }
  Report(state, times, ok);
  state.counters["cost_mean"] = horizon / std::max(ok, 1);  // T, over the converged solves
}
BENCHMARK(BM_MinTime)->Arg(0)->Arg(1)->ArgName("warm")->Iterations(200)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace harrier::planner

BENCHMARK_MAIN();
