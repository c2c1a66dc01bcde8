// IPOPT collocation comparator timing, the counterpart of ntg_bench.cpp: the hover
// MPC on the same 6 m closed-loop sequence (T in {1.5, 2, 3, 4, 6} s) cold and warm, and the
// minimum-time problem cold and warm, with the same counters median_us / p99_us /
// converged_frac. Run pinned beside harrier_ntg_bench for the side-by-side table:
//   taskset -c 1 harrier_collocation_bench --benchmark_out=collocation.json --benchmark_out_format=json
#include <benchmark/benchmark.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "harrier/collocation/collocation.hpp"
#include "harrier/examples/min_time.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/hover_mpc.hpp"
#include "hover_sequence.hpp"

namespace harrier::collocation {
namespace {

namespace bench = planner::bench;
using bench::Sample;

void Report(benchmark::State& state, const bench::Times& t, int ok, long iterations) {
  bench::Report(state, t, ok);
  state.counters["ipopt_its_mean"] = static_cast<double>(iterations) / t.wall_us.size();
}

void BM_CollocationHoverMpc(benchmark::State& state) {
  planner::HoverMpcConfig cfg;
  cfg.horizon_s = state.range(0) / 10.0;
  const bool warm = state.range(1) != 0;
  const std::vector<Sample> seq = bench::StoredSequence(state, cfg);
  if (seq.empty()) return;
  HoverMpcCollocation col(cfg);
  bench::Times times;
  int ok = 0;
  long its = 0;
  double cost = 0.0;
  size_t k = 0;
  for (auto _ : state) {
    const Sample& s = seq[k % seq.size()];
    if (!warm) col.Reset();
    if (warm && k % seq.size() == 0) {
      col.Reset();  // the sequence restarts at the 6 m offset: prime it, untimed
      state.PauseTiming();
      col.Solve(s.t, s.x, s.u, {});
      state.ResumeTiming();
      ++k;
      continue;
    }
    const double cpu0 = bench::ThreadCpuUs();
    const CollocationResult r = col.Solve(s.t, s.x, s.u, {});
    times.Add(1e6 * r.solve_time_s, bench::ThreadCpuUs() - cpu0);
    ok += r.ok() ? 1 : 0;
    its += r.iterations;
    cost += r.ok() ? r.cost : 0.0;
    ++k;
  }
  Report(state, times, ok, its);
  state.counters["cost_mean"] = cost / std::max(ok, 1);  // over the converged solves
}
BENCHMARK(BM_CollocationHoverMpc)
    ->ArgsProduct({{15, 20, 30, 40, 60}, {0, 1}})
    ->ArgNames({"T_ds", "warm"})
    ->Iterations(200)
    ->Unit(benchmark::kMicrosecond);

void BM_CollocationMinTime(benchmark::State& state) {
  const bool warm = state.range(0) != 0;
  const examples::MinTimeConfig cfg;
  MinTimeCollocation col(cfg);
  col.Solve();
  bench::Times times;
  int ok = 0;
  long its = 0;
  double horizon = 0.0;
  int k = 0;
  for (auto _ : state) {
    // Goal alternates between xf and xf + 10 cm, as in ntg_bench.cpp.
    const double xf = cfg.xf_m + ((k++ % 2) ? 0.1 : 0.0);
    col.SetFinalPosition(xf, cfg.zf_m);
    const double cpu0 = bench::ThreadCpuUs();
    const CollocationResult r = col.Solve(warm);
    times.Add(1e6 * r.solve_time_s, bench::ThreadCpuUs() - cpu0);
    ok += r.ok() ? 1 : 0;
    its += r.iterations;
    horizon += r.ok() ? r.horizon_s : 0.0;
  }
  Report(state, times, ok, its);
  state.counters["cost_mean"] = horizon / std::max(ok, 1);  // T, over the converged solves
}
BENCHMARK(BM_CollocationMinTime)->Arg(0)->Arg(1)->ArgName("warm")->Iterations(40)->Unit(benchmark::kMicrosecond);

// The unconstrained PVTOL regulation of user_problem_bench.cpp (BM_UserProblem): cold
// from the start hover, warm from the previous solution, the start alternately at x0 and
// x0 + 1 cm.
void BM_CollocationUserProblem(benchmark::State& state) {
  const examples::PvtolRegulationConfig cfg;
  const bool warm = state.range(0) != 0;
  PvtolRegulationCollocation col(cfg);
  col.Solve(false);  // primes the warm start
  bench::Times times;
  int ok = 0;
  long its = 0;
  int k = 0;
  double cost = 0.0;
  for (auto _ : state) {
    col.SetStart(cfg.x0_m + (++k % 2 ? 0.01 : 0.0), cfg.y0_m);
    const double cpu0 = bench::ThreadCpuUs();
    const CollocationResult r = col.Solve(warm);
    times.Add(1e6 * r.solve_time_s, bench::ThreadCpuUs() - cpu0);
    ok += r.ok() ? 1 : 0;
    its += r.iterations;
    cost += r.cost;
  }
  Report(state, times, ok, its);
  state.counters["cost_mean"] = cost / std::max(k, 1);
}
BENCHMARK(BM_CollocationUserProblem)->Arg(0)->Arg(1)->ArgName("warm")->Iterations(400)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace harrier::collocation

BENCHMARK_MAIN();
