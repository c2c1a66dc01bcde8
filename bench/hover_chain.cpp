// The warm-started chain of hover MPC solves over the 6 m sequence, one line per solve
// (docs/ntg.md, "Where the p99 comes from"): status, SQP iterations, cost, the residual of
// the third row of eq. (20) at the breakpoints and on a 600-point grid, the F_Xb range on
// that grid, and the solve time. The same states and solver settings as harrier_ntg_bench's
// BM_HoverMpc/warm:1/check:0.
//   harrier_hover_chain [--tracked] [--cold] [--branches] [--generate] [T_s [breakpoints [intervals]]]
//   (defaults 3 11 4)
// --tracked: the sequence's plant flies the tracker's 2-DOF law in place of the plan's
// feedforward alone (at the plant's 1 kHz on the true state; the deployed tracker runs at
// 200 Hz on the estimate).
// --cold: every state solved from a cold start (BM_HoverMpc/warm:0), with the message of
// each failure.
// --branches: the map of local minima behind the chain (docs/ntg.md, "Where the tail comes from"): per state
// the warm chain's cost beside a cold solve's; then, from every state where the cold
// solve is over 2 % cheaper, the warm chain started there, until it meets the first chain.
// The states are the stored sequence the benchmark times (hover_sequence.hpp) for the
// sizings it stores; --generate (implied by --tracked, and by a sizing not stored) flies
// the sequence with the current planner instead.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "harrier/tracker/controller.hpp"
#include "hover_sequence.hpp"

namespace {

using harrier::planner::HoverMpcConfig;
using harrier::planner::PlannerSolution;
using harrier::planner::HoverMpc;

// A failed solve's cost is printed negative.
double SignedCost(const PlannerSolution& s) { return s.ok() ? s.cost : -s.cost; }

int PrintBranches(const HoverMpcConfig& cfg, const std::vector<harrier::planner::bench::Sample>& seq) {
  const size_t n = seq.size();
  std::vector<double> warm(n), cold(n), cold_ms(n);
  HoverMpc chain(cfg), fresh(cfg);
  for (size_t k = 0; k < n; ++k) {
    warm[k] = SignedCost(chain.Solve(seq[k].t, seq[k].x, seq[k].u, {}));
    fresh.Reset();
    const PlannerSolution c = fresh.Solve(seq[k].t, seq[k].x, seq[k].u, {});
    cold[k] = SignedCost(c);
    cold_ms[k] = 1e3 * c.solve_time_s;
  }
  std::printf("%3s %10s %10s %12s\n", "k", "warm cost", "cold cost", "cold [ms]");
  for (size_t k = 0; k < n; ++k) std::printf("%3zu %10.2f %10.2f %12.2f\n", k, warm[k], cold[k], cold_ms[k]);
  std::printf("warm chains from the cold solves over 2 %% cheaper (k:cost(ms), F = failed, "
              "'= warm' where it meets the first chain):\n");
  for (size_t k0 = 0; k0 < n; ++k0) {
    if (!(cold[k0] > 0.0 && cold[k0] < 0.98 * warm[k0])) continue;
    HoverMpc branch(cfg);
    std::printf("from %zu:", k0);
    for (size_t k = k0; k < n; ++k) {
      const PlannerSolution s = branch.Solve(seq[k].t, seq[k].x, seq[k].u, {});
      std::printf(" %zu:%.1f%s(%.1f)", k, s.cost, s.ok() ? "" : "F", 1e3 * s.solve_time_s);
      if (k > k0 && s.ok() && std::abs(s.cost - warm[k]) < 1e-3 * std::abs(warm[k])) {
        std::printf(" = warm");
        break;
      }
    }
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace harrier;
  using namespace harrier::planner;
  bool tracked = false, cold = false, generate = false, branches = false;
  HoverMpcConfig cfg;
  cfg.cold_check_ratio = 0.0;  // the solve alone
  CLI::App app{
      "The warm-started chain of hover MPC solves over the stored 6 m sequence, one "
      "line per solve (docs/ntg.md, \"Where the p99 comes from\")."};
  app.add_flag("--tracked", tracked,
               "the sequence's plant flies the tracker's 2-DOF law (implies --generate)");
  app.add_flag("--cold", cold, "every state solved from a cold start, with each failure's message");
  app.add_flag("--branches", branches, "the map of local minima behind the chain");
  app.add_flag("--generate", generate,
               "fly the sequence with the current planner, not the stored one");
  // Positional, in this order, each optional; the defaults are HoverMpcConfig's.
  app.add_option("T_s", cfg.horizon_s, "horizon [s]")->capture_default_str();
  app.add_option("breakpoints", cfg.num_breakpoints, "breakpoints per horizon")
      ->capture_default_str();
  app.add_option("intervals", cfg.spline.intervals, "spline intervals")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (const std::string err = cfg.Validate(); !err.empty()) {
    std::fprintf(stderr, "harrier_hover_chain: %s\n", err.c_str());
    return 2;
  }
  tracker::TrackerConfig tracker_config;  // the gains of deploy/tracker.pbtxt
  tracker_config.theta_kp_n_per_rad = 1.0;
  tracker_config.theta_kd_n_s_per_rad = 0.2;
  const tracker::TwoDofController ctrl(model::DuctedFan(cfg.params), tracker_config);
  bench::Feedback feedback;
  if (tracked) {
    feedback = [&](const model::StateVector& x, const model::DesiredPoint& d) {
      return ctrl.Compute(x, tracker::Reference{d.state, d.input, true});
    };
  }
  std::vector<bench::Sample> seq;
  bool stored = false;
  for (const HoverMpcConfig& c : bench::StoredSizings()) stored = stored || bench::SequenceKey(c) == bench::SequenceKey(cfg);
  if (stored && !generate && !tracked) {
    std::string error;
    seq = bench::LoadHoverSequence(bench::DefaultSequencePath(), bench::SequenceKey(cfg), &error);
    if (seq.empty()) {
      std::fprintf(stderr, "harrier_hover_chain: %s\n", error.c_str());
      return 1;
    }
    std::printf("states: %s of %s\n", bench::SequenceKey(cfg).c_str(), bench::DefaultSequencePath().c_str());
  } else {
    seq = bench::HoverSequence(cfg, bench::kSequenceLength, feedback);
    std::printf("states: flown with this planner%s\n", tracked ? " under the tracker" : "");
  }
  if (branches) return PrintBranches(cfg, seq);
  HoverMpc planner(cfg);
  planner.Solve(seq[0].t, seq[0].x, seq[0].u, {});  // primes the warm start, as the bench
  std::printf("%3s %-7s %5s %9s %10s %10s %15s %9s\n", "k", "status", "iters", "cost",
              "|Phi| bp", "|Phi| fine", "F_Xb fine [N]", "time [ms]");
  for (size_t k = 1; k < seq.size(); ++k) {
    const bench::Sample& s = seq[k];
    if (cold) planner.Reset();
    const PlannerSolution sol = planner.Solve(s.t, s.x, s.u, {});
    const model::SplineTrajectory& tr = sol.trajectory;
    double res_fine = 0.0, res_bp = 0.0, f_min = INFINITY, f_max = -INFINITY;
    if (!tr.outputs.empty()) {
      constexpr int kGrid = 600;
      for (int i = 0; i <= kGrid; ++i) {
        const model::DesiredPoint p = model::EvaluateDuctedFanTrajectory(cfg.params, tr, tr.horizon_s * i / kGrid);
        res_fine = std::max(res_fine, std::abs(p.dynamics_residual_n_m));
        f_min = std::min(f_min, p.input(0));
        f_max = std::max(f_max, p.input(0));
      }
      for (int i = 0; i < cfg.num_breakpoints; ++i) {
        const double t = tr.horizon_s * i / (cfg.num_breakpoints - 1);
        res_bp = std::max(res_bp, std::abs(model::EvaluateDuctedFanTrajectory(cfg.params, tr, t).dynamics_residual_n_m));
      }
    }
    // ok, or how it came about: "ok-al" (the SQP failed, its AL fallback converged),
    // "ok-cold" (solved from a cold start: the warm solve failed and the planner retried
    // cold, or the previous solve had failed).
    const char* status = !sol.ok() ? "failed"
                         : sol.message.find("augmented Lagrangian fallback") != std::string::npos ? "ok-al"
                         : !cold && !sol.warm_started ? "ok-cold"
                                                      : "ok";
    std::printf("%3zu %-7s %5d %9.2f %10.1e %10.2f  [%5.2f, %5.2f] %9.2f\n", k, status,
                sol.outer_iterations, sol.cost, res_bp, res_fine, f_min, f_max, 1e3 * sol.solve_time_s);
    if (cold && !sol.ok()) std::printf("    %s\n", sol.message.c_str());
  }
  return 0;
}
