#pragma once
// The paper's receding-horizon hover controller (sec. 5.3, eq. 21) on the partially flat
// ducted fan (ducted_fan_flat.hpp):
//
//   min  int_0^T 1/2 (x_hat'Q x_hat + u_hat'R u_hat) dt + gamma x_hat(T)' P x_hat(T)
//   s.t. Phi(Z(t_i)) = 0,  F_Xb^min <= F_Xb(t_i) <= F_Xb^max,  F_Zb^min <= F_Zb(t_i) <= F_Zb^max
//        x(0) = x0 (eliminated exactly), optionally u(0) = u_prev(t_i) (sec. 5.3: the
//        initial-input tie, eliminated by fixing x''(0), z''(0))
//   x_hat = (x - x_T, z - z_T, theta - pi/2, x', z', theta'),  u_hat = (F_Xb - m g_eff, F_Zb)
//   and the environment (model/customization.hpp) at every breakpoint:
//        z_ceiling <= z(t_i) <= z_floor,
//        |p(t_i) - c|^2 / r^2 >= 1                      for each keep-out circle,
//        ((dx / a)^4 + (dz / b)^4) / 2 >= 1              for each keep-out box (centre c,
//        half sizes a, b): a rounded square through the box's corners, which contains it.
//
// The model does not depend on the position (x, z), so the problem is solved in
// target-relative coordinates and the returned spline is shifted back (a B-spline plus a
// constant is the same spline with every coefficient plus that constant).
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "harrier/model/customization.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_trajectory.hpp"
#include "harrier/model/types.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/clf.hpp"

namespace harrier::planner {

struct HoverMpcConfig {
  model::DuctedFanParams params;
  double horizon_s = 3.0;     // T, the paper uses 1.5-6 s
  // The paper used 11 and 16 breakpoints with 8 coefficients per output. With 16, the
  // 16 equalities Phi(t_i) = 0 meet 24 - 6 - 2 = 16 free coefficients (initial state and
  // input tie eliminated): a square system with no freedom left for the cost, which the
  // AL cannot drive below ~3e-5 (docs/ntg.md). 11 leaves 5 degrees of freedom.
  int num_breakpoints = 11;
  // Points between neighbouring breakpoints where the input bounds, the z excursion and
  // the environment are enforced as well (the dynamics and the cost stay at the
  // breakpoints): without them a plan may leave its input bounds between breakpoints.
  int intermediate_points = 0;
  model::BSplineSpec spline{5, 4, 4};  // quartic, C3, 4 intervals: 8 coefficients per output
  Eigen::Matrix<double, 6, 1> q_diag =
      (Eigen::Matrix<double, 6, 1>() << 4, 15, 4, 1, 3, 0.3).finished();
  Eigen::Vector2d r_diag{0.5, 0.5};
  double clf_gamma = 0.075;
  double fxb_min_n = 0.0;     // ASSUMPTION: thrust cannot reverse
  double fxb_max_n = 9.0;     // paper: F_Xb^max = 9 N
  double fzb_min_n = -ntg::kInf;   // the paper bounds only F_Xb
  double fzb_max_n = ntg::kInf;
  bool tie_initial_input = true;
  // |z - z_target| <= this at every breakpoint [m]: keeps plans inside the stand's
  // vertical travel (2 m; the target at mid-height). ASSUMPTION: the paper states no state
  // constraint; without one, long horizons climb into the stand's end stop. kInf: none.
  double max_z_excursion_m = ntg::kInf;
  // Lyapunov check of the warm start. With the CLF terminal cost the optimal cost is a
  // Lyapunov function of the closed loop (it cannot grow without a disturbance), so a
  // warm-started cost above cold_check_ratio x the lowest cost since the last check, plus
  // cold_check_floor, means a disturbance or a warm start that followed a bad local
  // minimum (seen after a 0.2 s stall: converged plans whose cost grew 1000x while the
  // fan diverged). The same state is then also solved cold and the cheaper plan kept.
  // 0: never.
  double cold_check_ratio = 2.0;
  double cold_check_floor = 0.02;
  // Real-time iterations (HoverMpc::SolveRealTime): a plan that violates a constraint row
  // by more than this (N for the pitch dynamics and the inputs, m for the positions),
  // measured before the next preparation, makes the next estimate a full solve.
  double rti_max_violation = 0.05;
  // Environment, world frame (z down); none by default. Enforced at the breakpoints with
  // every region grown by region_margin_m (the tracking error, and the path between
  // breakpoints, which CheckPlan checks against the regions themselves).
  double region_margin_m = 0.05;
  double z_floor_m = ntg::kInf;
  double z_ceiling_m = -ntg::kInf;
  std::vector<model::KeepOutCircle> circles;
  std::vector<model::KeepOutBox> boxes;
  ntg::NtgOptions solver;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

struct HoverTarget {
  double x_m = 0.0;  // hover position, world frame (z down)
  double z_m = 0.0;
};

/// The NTG problem in target-relative coordinates with x0 = hover at the origin (set the
/// initial values before solving). The environment rows read the target from `target`
/// when they are evaluated (required when the config has an environment). Throws
/// std::invalid_argument on a bad config or CLF. Its stage cost and constraint rows share a
/// memo of the flat map: evaluate one problem from one thread at a time (as NtgSolver does).
ntg::OcpProblem MakeHoverMpcProblem(const HoverMpcConfig& config, const HoverClf& clf,
                                    std::shared_ptr<const HoverTarget> target = nullptr);

/// `base` with the mission, condition and environment overrides of `c` (not validated:
/// HoverMpc's constructor does that).
HoverMpcConfig Customized(const HoverMpcConfig& base, const model::Customization& c);

/// The environment of `config` (floor, ceiling, regions) as a customization's, for
/// model::RegionClearance; has_regions() false when it has none.
model::Customization EnvironmentOf(const HoverMpcConfig& config);

/// Plausible against the configured vehicle: input bounds within the configured ones (a
/// customization narrows them), mass, inertia and weight within kMaxModelFactor of the
/// configured values; cost weights (q, r, the CLF's gamma) within kMaxWeightFactor of the
/// configured ones (a configured 0 up to kMaxWeightFactor; the CLF cannot be switched off),
/// the horizon within kMaxHorizonFactor. Empty, or the reason naming the field.
inline constexpr double kMaxModelFactor = 1.5;
inline constexpr double kMaxWeightFactor = 1000.0;
inline constexpr double kMaxHorizonFactor = 4.0;
std::string PlausibleCustomization(const HoverMpcConfig& base, const model::Customization& c);

/// The customization's own rules (model::Validate), plausibility, and the rules of the
/// config it makes. Empty when it can be applied with the vehicle at (x_m, z_m), else the
/// reason.
std::string ValidateCustomization(const HoverMpcConfig& base, const model::Customization& c,
                                  double x_m, double z_m);

struct PlannerSolution {
  ntg::NtgStatus status = ntg::NtgStatus::kInvalidInput;
  std::string message;
  double cost = 0.0;
  double max_violation = 0.0;
  int iterations = 0;         // inner iterations (all outer rounds)
  int outer_iterations = 0;   // of every solve this call ran (a cold retry or check too)
  double solve_time_s = 0.0;
  double t0_s = 0.0;          // trajectory time 0 corresponds to this time
  bool warm_started = false;
  bool cold_checked = false;    // the Lyapunov check ran a cold solve as well
  bool cold_kept = false;       // ... and the cold plan was the cheaper one
  bool real_time = false;       // one real-time iteration's feedback (SolveRealTime)
  model::SplineTrajectory trajectory;  // absolute coordinates; outputs (x, z, theta)
  bool ok() const { return status == ntg::NtgStatus::kConverged; }
};

/// The solver's result as the planner's (status, cost, iterations, time, trajectory);
/// warm_started, cold_checked and cold_kept are left as they are.
void CopyResult(const ntg::NtgResult& r, PlannerSolution* out);

/// The receding-horizon hover MPC (paper sec. 5.3); RecedingHorizonPlanner drives it.
/// Keeps one NTG solver alive; each Solve() warm-starts from the previous solution
/// shifted by the elapsed time and keeps the AL multipliers. Never throws in Solve().
class HoverMpc {
 public:
  /// Throws std::invalid_argument("HoverMpc(): ...") on a bad config.
  explicit HoverMpc(const HoverMpcConfig& config);

  /// t_s: time of the state estimate x0 [s]; u_prev_at_t0: the previous trajectory's input
  /// at t_s (used when tie_initial_input).
  PlannerSolution Solve(double t_s, const model::StateVector& x0,
                        const model::InputVector& u_prev_at_t0, const HoverTarget& target);
  /// Real-time iterations: the feedback phase for the estimate at t_s, the iteration
  /// prepared by PrepareRealTime() (ntg::NtgSolver::FeedbackRealTimeIteration). Falls back
  /// to Solve() (full convergence) when no iteration is prepared (the first estimate,
  /// after a failure), the target moved, t_s is over 50 ms from the prepared time, the
  /// last plan was far from a solution (rti_max_violation, or a cost above the Lyapunov
  /// check's threshold: the full solve then runs the check), or the iteration's QP fails.
  PlannerSolution SolveRealTime(double t_s, const model::StateVector& x0,
                                const model::InputVector& u_prev_at_t0, const HoverTarget& target);
  /// The preparation phase for the estimate expected at t_next_s, to run between
  /// estimates: the last plan shifted to t_next_s, its own state and input there as the
  /// predicted initial values, the QP built. Not status kConverged: nothing prepared.
  ntg::NtgSolver::RealTimePreparation PrepareRealTime(double t_next_s);

  /// The next Solve() is a cold start (multipliers reset).
  void Reset();

  const HoverMpcConfig& config() const { return config_; }
  const HoverClf& clf() const { return clf_; }
  ntg::NtgSolver& solver() { return *solver_; }

 private:
  void ColdGuess(const model::StateVector& x0_rel);
  /// The eliminated initial values (x0 relative to the target, and the tied
  /// accelerations of u_prev) per output.
  std::vector<std::vector<double>> InitialValues(const model::StateVector& x_rel,
                                                 const model::InputVector& u_prev) const;
  /// The solver's plan as the planner's solution at t_s, in absolute coordinates.
  void Publish(const ntg::NtgResult& r, double t_s, const HoverTarget& target, PlannerSolution* out);

  HoverMpcConfig config_;
  HoverClf clf_;
  std::shared_ptr<HoverTarget> target_ = std::make_shared<HoverTarget>();  // the rows' view
  std::unique_ptr<ntg::NtgSolver> solver_;
  bool has_previous_ = false;
  double reference_cost_ = 0.0;  // lowest cost since the last Lyapunov check
  double t_prev_s_ = 0.0;
  HoverTarget target_prev_;
  bool rti_prepared_ = false;  // an iteration is prepared for rti_t_s_
  double rti_t_s_ = 0.0;
};

}  // namespace harrier::planner
