#pragma once
// Shared by ntg_bench.cpp and collocation_bench.cpp, so that NTG and the IPOPT comparator
// are timed on exactly the same states: the closed-loop sequence of the 6 m offset (NTG
// planner, the plant following its feedforward for 50 ms per solve), and the counters.
#include <algorithm>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/integrator.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::planner::bench {

struct Sample {
  double t;
  model::StateVector x;
  model::InputVector u;
};

inline model::StateVector Hover(double x) {
  model::StateVector q;
  q << x, 0, M_PI / 2, 0, 0, 0;
  return q;
}

inline std::vector<Sample> HoverSequence(const HoverMpcConfig& cfg, int n) {
  RecedingHorizonPlanner planner(cfg);
  const model::DuctedFan plant(cfg.params);
  std::vector<Sample> seq;
  Sample s{0.0, Hover(-6.0), plant.HoverInput()};
  for (int k = 0; k < n; ++k) {
    seq.push_back(s);
    const PlannerSolution sol = planner.Solve(s.t, s.x, s.u, {});
    // A failed solve may return no trajectory: the plant then holds the last input.
    const bool have = !sol.trajectory.outputs.empty();
    for (int m = 0; m < 50; ++m) {
      const model::InputVector u =
          have ? EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3 + 5e-4).input
               : s.u;
      s.x = model::Rk4Step(plant, s.x, u, 1e-3);
    }
    if (have) s.u = EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, 0.05).input;
    s.t += 0.05;
  }
  return seq;
}

/// median_us, p99_us (nearest rank), converged_frac and solves of per-solve wall times.
inline void Report(benchmark::State& state, std::vector<double> us, int ok) {
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) {
    return us[std::min(us.size() - 1, static_cast<size_t>(q * us.size()))];
  };
  state.counters["median_us"] = at(0.5);
  state.counters["p99_us"] = at(0.99);
  state.counters["converged_frac"] = static_cast<double>(ok) / us.size();
  state.counters["solves"] = static_cast<double>(us.size());
}

}  // namespace harrier::planner::bench
