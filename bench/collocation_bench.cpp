// IPOPT collocation comparator timing (issue 3), the counterpart of ntg_bench.cpp: the hover
// MPC on the same 6 m closed-loop sequence (T in {1.5, 2, 3, 4, 6} s) cold and warm, and the
// minimum-time problem cold and warm, with the same counters median_us / p99_us /
// converged_frac. Run pinned beside harrier_ntg_bench for the side-by-side table:
//   taskset -c 1 harrier_collocation_bench --benchmark_out=collocation.json --benchmark_out_format=json
#include <algorithm>
#include <vector>

#include <benchmark/benchmark.h>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/planner/collocation.hpp"
#include "harrier/planner/hover_mpc.hpp"
#include "harrier/planner/min_time.hpp"

namespace harrier::planner {
namespace {

struct Sample {
  double t;
  model::StateVector x;
  model::InputVector u;
};

model::StateVector Hover(double x) {
  model::StateVector q;
  q << x, 0, M_PI / 2, 0, 0, 0;
  return q;
}

// The closed-loop sequence of the 6 m offset test, generated exactly as in ntg_bench.cpp
// (NTG planner, plant following its feedforward for 50 ms per solve), so both binaries time
// the same states.
std::vector<Sample> HoverSequence(const HoverMpcConfig& cfg, int n) {
  RecedingHorizonPlanner planner(cfg);
  const model::DuctedFan plant(cfg.params);
  std::vector<Sample> seq;
  Sample s{0.0, Hover(-6.0), plant.HoverInput()};
  for (int k = 0; k < n; ++k) {
    seq.push_back(s);
    const PlannerSolution sol = planner.Solve(s.t, s.x, s.u, {});
    // A failed solve may return no trajectory: hold the last input (ntg_bench.cpp assumes
    // every solve returns one).
    const bool have = !sol.trajectory.outputs.empty();
    for (int m = 0; m < 50; ++m) {
      const model::InputVector u =
          have ? EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3 + 5e-4).input : s.u;
      const model::StateVector k1 = plant.Derivative(s.x, u);
      const model::StateVector k2 = plant.Derivative(s.x + 5e-4 * k1, u);
      const model::StateVector k3 = plant.Derivative(s.x + 5e-4 * k2, u);
      const model::StateVector k4 = plant.Derivative(s.x + 1e-3 * k3, u);
      s.x += 1e-3 / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    if (have) s.u = EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, 0.05).input;
    s.t += 0.05;
  }
  return seq;
}

void Report(benchmark::State& state, std::vector<double> us, int ok, long iterations) {
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) { return us[std::min(us.size() - 1, static_cast<size_t>(q * us.size()))]; };
  state.counters["median_us"] = at(0.5);
  state.counters["p99_us"] = at(0.99);
  state.counters["converged_frac"] = static_cast<double>(ok) / us.size();
  state.counters["solves"] = static_cast<double>(us.size());
  state.counters["ipopt_its_mean"] = static_cast<double>(iterations) / us.size();
}

void BM_CollocationHoverMpc(benchmark::State& state) {
  HoverMpcConfig cfg;
  cfg.horizon_s = state.range(0) / 10.0;
  const bool warm = state.range(1) != 0;
  const std::vector<Sample> seq = HoverSequence(cfg, 40);
  HoverMpcCollocation col(cfg);
  std::vector<double> us;
  int ok = 0;
  long its = 0;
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
    const CollocationResult r = col.Solve(s.t, s.x, s.u, {});
    us.push_back(1e6 * r.solve_time_s);
    ok += r.ok() ? 1 : 0;
    its += r.iterations;
    ++k;
  }
  Report(state, us, ok, its);
}
BENCHMARK(BM_CollocationHoverMpc)
    ->ArgsProduct({{15, 20, 30, 40, 60}, {0, 1}})
    ->ArgNames({"T_ds", "warm"})
    ->Iterations(200)
    ->Unit(benchmark::kMicrosecond);

void BM_CollocationMinTime(benchmark::State& state) {
  const bool warm = state.range(0) != 0;
  const MinTimeConfig cfg;
  MinTimeCollocation col(cfg);
  col.Solve();
  std::vector<double> us;
  int ok = 0;
  long its = 0;
  int k = 0;
  for (auto _ : state) {
    // Goal alternates between xf and xf + 10 cm, as in ntg_bench.cpp.
    const double xf = cfg.xf_m + ((k++ % 2) ? 0.1 : 0.0);
    col.SetFinalPosition(xf, cfg.zf_m);
    const CollocationResult r = col.Solve(warm);
    us.push_back(1e6 * r.solve_time_s);
    ok += r.ok() ? 1 : 0;
    its += r.iterations;
  }
  Report(state, us, ok, its);
}
BENCHMARK(BM_CollocationMinTime)->Arg(0)->Arg(1)->ArgName("warm")->Iterations(40)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace harrier::planner

BENCHMARK_MAIN();
