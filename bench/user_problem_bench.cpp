// A problem as a user writes it with the public API (OcpProblem, AutoDiffPointFunction, no
// NonlinearFlatMask hints) against the same problem with its hints, and against a
// Levenberg-Marquardt floor: ceres::TinySolver on the same residuals (the solver's own
// cost function), no NTG solver around it. The problem is the unconstrained PVTOL
// regulation of examples::MakePvtolRegulation (12 variables). Cold: from the start hover
// (constant outputs). Warm: from the previous optimum, the start moved 1 cm (alternately
// x0 and x0 + 1 cm). Counters as ntg_bench's, plus cost_mean (the converged cost).
#include <benchmark/benchmark.h>
#include <ceres/tiny_solver.h>

#include <chrono>
#include <vector>

#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/ntg/solver.hpp"
#include "hover_sequence.hpp"

namespace harrier::planner {
namespace {

using bench::Report;

double WallUsSince(std::chrono::steady_clock::time_point t0) {
  return 1e-3 * std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
}

// One solve per benchmark iteration, the start alternately at the config's x0 and 1 cm
// further (set on `solver`, whose residuals both solvers use). reset(): the cold start, if
// any. solve(): returns {converged, iterations, cost}. Reports the counters.
struct SolveOutcome {
  bool ok;
  int iterations;
  double cost;
};
template <typename Reset, typename Solve>
void TimeAlternatingStarts(benchmark::State& state, const examples::PvtolRegulationConfig& cfg,
                           ntg::NtgSolver* solver, Reset reset, Solve solve) {
  bench::Times times;
  int ok = 0;
  int k = 0;
  double cost = 0.0;
  for (auto _ : state) {
    ++k;
    solver->SetInitialValues(0, examples::PvtolHoverInitialValues(cfg, cfg.x0_m + (k % 2 ? 0.01 : 0.0), cfg.y0_m)[0]);
    reset();
    const double cpu0 = bench::ThreadCpuUs();
    const auto t0 = std::chrono::steady_clock::now();
    const SolveOutcome r = solve();
    times.Add(WallUsSince(t0), bench::ThreadCpuUs() - cpu0, r.iterations);
    ok += r.ok ? 1 : 0;
    cost += r.cost;
  }
  Report(state, times, ok);
  state.counters["cost_mean"] = cost / std::max(k, 1);
}

void BM_UserProblem(benchmark::State& state) {
  examples::PvtolRegulationConfig cfg;
  cfg.declare_structure = state.range(0) != 0;
  const bool warm = state.range(1) != 0;
  ntg::NtgSolver solver(examples::MakePvtolRegulation(cfg));
  solver.SetGuess(examples::PvtolRegulationGuess(cfg));
  solver.Solve();  // primes the warm start
  TimeAlternatingStarts(
      state, cfg, &solver,
      [&] {
        if (warm) return;
        solver.ResetMultipliers();
        solver.SetGuess(examples::PvtolRegulationGuess(cfg));
      },
      [&] {
        const ntg::NtgResult r = solver.Solve();
        return SolveOutcome{r.ok(), r.outer_iterations, r.cost};
      });
}
BENCHMARK(BM_UserProblem)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"hints", "warm"})
    ->Iterations(400)
    ->Unit(benchmark::kMicrosecond);

// ceres::TinySolver's function concept over a ceres::CostFunction with one parameter
// block (its Jacobian is row-major, TinySolver's column-major).
struct CostFunctionAdapter {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = Eigen::Dynamic };
  const ceres::CostFunction* function;
  int NumResiduals() const { return function->num_residuals(); }
  int NumParameters() const { return function->parameter_block_sizes()[0]; }
  bool operator()(const double* x, double* residuals, double* jacobian) const {
    if (jacobian == nullptr) return function->Evaluate(&x, residuals, nullptr);
    row_major.resize(NumResiduals(), NumParameters());
    double* blocks[] = {row_major.data()};
    if (!function->Evaluate(&x, residuals, blocks)) return false;
    Eigen::Map<Eigen::MatrixXd>(jacobian, NumResiduals(), NumParameters()) = row_major;
    return true;
  }
  mutable Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major;
};

void BM_UserProblemTinySolverFloor(benchmark::State& state) {
  examples::PvtolRegulationConfig cfg;
  cfg.declare_structure = false;
  const bool warm = state.range(0) != 0;
  // The NTG solver only builds the residuals (the problem has no constraint rows, so its
  // cost function is the cost's residuals alone) and the variables of the cold guess.
  ntg::NtgSolver solver(examples::MakePvtolRegulation(cfg));
  solver.SetGuess(examples::PvtolRegulationGuess(cfg));
  const Eigen::VectorXd cold = solver.variables();
  CostFunctionAdapter f{&solver.cost_function(), {}};
  // TinySolver's default tolerances (|cost change| < 1e-6, gradient 1e-10, step 1e-8
  // relative), as a hand-written solve would use them; cost_mean shows the plan quality.
  ceres::TinySolver<CostFunctionAdapter> tiny;
  tiny.options.max_num_iterations = 100;
  Eigen::VectorXd v = cold;
  tiny.Solve(f, &v);
  TimeAlternatingStarts(
      state, cfg, &solver,
      [&] {
        if (!warm) v = cold;
      },
      [&] {
        const auto& summary = tiny.Solve(f, &v);
        return SolveOutcome{summary.status != ceres::TinySolver<CostFunctionAdapter>::HIT_MAX_ITERATIONS,
                            summary.iterations, summary.final_cost};
      });
}
BENCHMARK(BM_UserProblemTinySolverFloor)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("warm")
    ->Iterations(400)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace harrier::planner
