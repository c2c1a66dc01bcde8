#pragma once
// Shared by ntg_bench.cpp and collocation_bench.cpp, so that NTG and the IPOPT comparator
// are timed on exactly the same states: the closed-loop sequence of the 6 m offset (NTG
// planner, the plant following its feedforward for 50 ms per solve), and the counters.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <functional>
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

/// The input applied to the plant at time t into a plan: by default its feedforward;
/// harrier_hover_chain --tracked passes the tracker's 2-DOF law on the true state.
using Feedback = std::function<model::InputVector(const model::StateVector& x, const DesiredPoint& d)>;

inline std::vector<Sample> HoverSequence(const HoverMpcConfig& cfg, int n, const Feedback& feedback = {}) {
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
      model::InputVector u = s.u;
      if (have && feedback) {
        u = feedback(s.x, EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3));
      } else if (have) {
        u = EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, m * 1e-3 + 5e-4).input;
      }
      s.x = model::Rk4Step(plant, s.x, u, 1e-3);
    }
    if (have) s.u = EvaluateDuctedFanTrajectory(cfg.params, sol.trajectory, 0.05).input;
    s.t += 0.05;
  }
  return seq;
}

/// This thread's CPU time [us]. Beside the wall time it separates the solver's own tail
/// from time the thread spent descheduled (this VM stalls threads for ~100 ms at p99).
inline double ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

/// Per-solve times [us]: wall (the solver's own solve_time_s) and this thread's CPU.
struct Times {
  std::vector<double> wall_us;
  std::vector<double> cpu_us;
  void Add(double wall, double cpu) {
    wall_us.push_back(wall);
    cpu_us.push_back(cpu);
  }
};

inline double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];  // nearest rank
}

/// median_us, p99_us (wall), cpu_median_us, cpu_p99_us, converged_frac and solves.
inline void Report(benchmark::State& state, const Times& t, int ok) {
  if (t.wall_us.empty()) return;
  state.counters["median_us"] = Quantile(t.wall_us, 0.5);
  state.counters["p99_us"] = Quantile(t.wall_us, 0.99);
  state.counters["cpu_median_us"] = Quantile(t.cpu_us, 0.5);
  state.counters["cpu_p99_us"] = Quantile(t.cpu_us, 0.99);
  state.counters["converged_frac"] = static_cast<double>(ok) / t.wall_us.size();
  state.counters["solves"] = static_cast<double>(t.wall_us.size());
}

}  // namespace harrier::planner::bench
