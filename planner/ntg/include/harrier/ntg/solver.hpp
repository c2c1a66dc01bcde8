#pragma once
// NTG solver (paper sec. 4.2, eq. 19): the problem of ocp.hpp transcribed over the
// B-spline coefficients y and solved as a constrained nonlinear least-squares problem.
//
// Variables v = (free coefficients of every output, [log T if the final time is free]).
// The coefficients fixed by OcpProblem::initial_values / final_values are solved for
// (triangular systems of the clamped basis at s = 0 and s = 1), so those conditions hold
// to rounding. Cost residuals r(v), cost J = 1/2 |r|^2:
//
//   initial cost:      r_0(Z(0))
//   integrated cost:   sqrt(w_i T) r_L(Z(t_i)),  i = 0..N-1 (trapezoid weights w_i on [0,1])
//   final cost:        r_f(Z(T))
//   constraints:       lb <= g(v) <= ub, one row per constraint value and breakpoint
//
// Back ends (NtgOptions::backend):
//   kSqp (default): SQP on the Lagrangian (src/sqp_iteration.cpp; the QP in src/sqp.hpp;
//     without constraint rows src/least_squares.cpp). A cold Solve() (no multipliers yet)
//     first runs the augmented Lagrangian below to max violation
//     sqp_cold_start_al_tolerance, for its basin and its multipliers.
//     Iteration at v, with J = dr/dv, G = dg/dv and lambda the last QP's multipliers:
//       QP:    min_d 1/2 d'H d + (J'r)'d  s.t.  lb <= g + G d <= ub,
//              H = J'J + S + u diag(J'J): S the second-order part of the Lagrangian's
//              Hessian (sqp_second_order, while lambda is of a sensible size), u the
//              Levenberg-Marquardt damping. If H is not positive definite, the QP gets
//              1/2 sigma |a'd - b|^2 for the equality rows (then also for the bounds of
//              the last active set: exact while they stay active), which changes neither
//              its solution nor its multipliers; failing that the iteration is
//              Gauss-Newton (S = 0), or with sqp_indefinite_gauss_newton off H's
//              eigenvalues are clipped. Dual active-set method, warm-started with the
//              last active set; elastic (l1 slacks) when the rows are inconsistent.
//       Step:  accepted when the l1 merit J + rho |viol|_1 or the augmented-Lagrangian
//              merit J + psi(g) falls by at least 1e-4 of its model's prediction; else
//              the second-order correction step; else Armijo backtracking on the l1
//              merit. u follows the ratio (as ceres::TinySolver) and grows on rejection.
//     Converged when max violation <= constraint_tolerance, u <= 1 and the step is below
//     sqp_step_tolerance or the predicted merit decrease below sqp_function_tolerance.
//     When the QP fails, u passes 1e8 or the iterations run out, and sqp_fallback is set:
//     the multipliers are reset and the augmented Lagrangian (kTinySolver) runs from the
//     SQP's last iterate.
//   kTinySolver / kCeresProblem (src/augmented_lagrangian.cpp): Powell-Hestenes-
//     Rockafellar augmented Lagrangian with the residual (v_u + v_l) / sqrt(mu) per
//     constraint row, where
//     v_u = max(0, lambda_u + mu (g - ub)), v_l = min(0, lambda_l + mu (g - lb)) (an
//     equality uses lambda + mu (g - b)); multiplier update lambda <- v_u + v_l. Outer
//     loop: inner LM solve (ceres::TinySolver, or one ceres::Problem kept alive);
//     multiplier update; penalty x penalty_growth when the violation fell by less than
//     4x. Converged when max violation <= constraint_tolerance and the inner solve
//     converged.
// Multipliers (and the SQP active set) are kept across Solve() calls (warm receding-
// horizon solves); the SQP writes its QP multipliers into lambda. An SQP fallback resets
// them, so the next Solve() is a cold start. Solve() never throws: failures come back as
// a status.
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "harrier/model/spline_trajectory.hpp"
#include "harrier/ntg/ocp.hpp"

namespace harrier::ntg {

enum class NtgBackend {
  kSqp,           // SQP with a dense active-set QP (default, fastest)
  kTinySolver,    // AL with ceres::TinySolver (dense LM on the normal equations)
  kCeresProblem,  // AL with one ceres::Problem kept alive, DENSE_NORMAL_CHOLESKY
};

struct NtgOptions {
  NtgBackend backend = NtgBackend::kSqp;
  double constraint_tolerance = 1e-6;  // max violation accepted, constraint units
  double initial_penalty = 10.0;       // mu at a cold start (10-100 worked; 1000 stalled far from the optimum)
  double penalty_growth = 10.0;
  double max_penalty = 1e7;
  int max_outer_iterations = 30;
  int max_inner_iterations = 100;
  double gradient_tolerance = 1e-10;    // inner: max |J' r| (scaled, TinySolver)
  double function_tolerance = 1e-12;    // inner: |cost change| <= this * (1 + cost)
  double parameter_tolerance = 1e-10;   // inner: |dv| <= this * (|v| + this)
  bool keep_multipliers = true;         // warm Solve() keeps lambda
  bool reset_penalty = false;           // warm Solve() restarts mu at initial_penalty
  // kSqp only.
  int sqp_max_iterations = 100;         // QP solves (accepted and rejected steps)
  double sqp_step_tolerance = 1e-8;     // converged when |d|_inf <= this * (1 + |v|_inf)
  double sqp_function_tolerance = 1e-9;  // or the predicted decrease <= this * (1 + J)
  double sqp_damping = 1e-4;            // initial LM u: H = J'J + u diag(J'J) (clamped)
  bool sqp_second_order = true;         // H = J'J + the Lagrangian's second-order part (else Gauss-Newton)
  bool sqp_fallback = true;             // on SQP failure, finish with the AL (kTinySolver)
  /// When the second-order model is not positive definite on the null space of the
  /// equalities (and of the bounds active in the previous QP, below): true = Gauss-Newton
  /// for that iteration, false = clip its eigenvalues (docs/ntg.md, "Alternatives
  /// considered").
  bool sqp_indefinite_gauss_newton = true;
  /// Before that, also add 1/2 sigma |a'd - b|^2 for the bounds active in the previous QP
  /// (exact while they stay active; docs/ntg.md).
  bool sqp_augment_active_bounds = true;
  /// Cold Solve() (no multipliers yet): the AL back end first, to this max violation,
  /// then the SQP from there (0 = SQP only). See docs/ntg.md.
  double sqp_cold_start_al_tolerance = 1e-2;
  /// Wall-clock budget of one Solve() [s] (0 = none). Checked at every SQP iteration and
  /// AL outer iteration; an AL inner solve gets only the iterations the budget still
  /// buys, at the rate measured so far. When it runs out: kTimeLimit, the last iterate.
  double max_solve_time_s = 0.0;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

enum class NtgStatus {
  kConverged,         // feasible to constraint_tolerance, inner solve converged
  kMaxIterations,     // outer iterations exhausted; the last iterate returned
  kNumericalFailure,  // non-finite values or the inner solver failed
  kInvalidInput,      // e.g. a non-finite initial value
  kTimeLimit,         // max_solve_time_s ran out; the last iterate returned
};
const char* ToString(NtgStatus status);

struct NtgResult {
  NtgStatus status = NtgStatus::kInvalidInput;
  std::string message;
  double cost = 0.0;           // J = phi_0 + int L + phi_f (quadrature), constraints excluded
  double max_violation = 0.0;  // max over constraint rows of the bound violation
  int outer_iterations = 0;    // AL rounds, or SQP iterations
  int inner_iterations = 0;    // LM iterations, or QP active-set iterations (+ any fallback's LM)
  double solve_time_s = 0.0;
  double horizon_s = 0.0;      // T (optimised when the final time is free)
  model::SplineTrajectory trajectory;
  bool ok() const { return status == NtgStatus::kConverged; }
};

class NtgEvaluator;  // the residual/Jacobian evaluation (src/evaluator.hpp)

class NtgSolver {
 public:
  /// Throws std::invalid_argument("NtgSolver(): ...") on an invalid problem or options.
  NtgSolver(OcpProblem problem, const NtgOptions& options = {});
  ~NtgSolver();
  NtgSolver(const NtgSolver&) = delete;
  NtgSolver& operator=(const NtgSolver&) = delete;

  /// Replace the eliminated boundary values of one output (same count as the problem's).
  /// Return false (and change nothing) on a size mismatch or a non-finite value.
  bool SetInitialValues(int output, const std::vector<double>& values);
  bool SetFinalValues(int output, const std::vector<double>& values);
  /// Fixed horizon T, or the next initial guess of a free T. False if not finite and > 0.
  bool SetHorizon(double horizon_s);

  /// Guess: full coefficient vectors per output (the eliminated ones are overwritten).
  bool SetGuess(const std::vector<Eigen::VectorXd>& coefficients);
  /// Warm start for receding horizon: the current guess shifted by dt, z_new(t) ~
  /// z_old(t + dt) (least squares over a fixed grid; held constant past T).
  void ShiftGuess(double dt_s);
  void ResetMultipliers();

  /// Everything a warm start carries over (variables, multipliers, penalty, SQP active
  /// set), to try another start and come back to this one.
  struct Snapshot {
    Eigen::VectorXd v;
    Eigen::VectorXd lambda;
    double mu = 0.0;
    std::vector<int> sqp_active;
    bool cold = true;
  };
  Snapshot Save() const;
  /// Restores a Snapshot of this solver (a size mismatch is ignored: nothing changes).
  void Restore(const Snapshot& snapshot);

  NtgResult Solve();
  /// Solve() with a wall-clock budget for this call only (0 = none), in place of
  /// options().max_solve_time_s.
  NtgResult Solve(double max_solve_time_s);

  /// Real-time iterations (the idea of SQP-RTI: one SQP iteration per state estimate,
  /// split so that little is left to do once the estimate arrives). Fixed final time only.
  /// Preparation: at the current variables and initial values (a prediction of the next
  /// estimate's, typically after ShiftGuess), evaluates the residuals, their Jacobian in
  /// the variables and in the initial values, and the Lagrangian curvature with the
  /// current multipliers, and builds the convexified QP. Reports that point's cost and
  /// max violation (how far the iterations are from a solution).
  struct RealTimePreparation {
    NtgStatus status = NtgStatus::kInvalidInput;  // kConverged: prepared
    std::string message;
    double cost = 0.0;
    double max_violation = 0.0;
    double time_s = 0.0;
  };
  RealTimePreparation PrepareRealTimeIteration();
  /// Feedback: the initial values of the estimate (per output, as SetInitialValues), their
  /// change from the prepared ones folded into the QP to first order, the QP solved and
  /// the full step taken. kConverged means the step was taken (cost and max_violation are
  /// the prepared point's; the next preparation measures the new one); otherwise the
  /// variables are unchanged. Any other call in between (Solve, SetGuess, ...) discards
  /// the preparation: then kInvalidInput.
  NtgResult FeedbackRealTimeIteration(const std::vector<std::vector<double>>& initial_values);

  /// Cost and max violation at the current variables and boundary values (values only,
  /// no derivatives). False on non-finite values.
  bool Measure(double* cost, double* max_violation) const;

  const OcpProblem& problem() const;
  const NtgOptions& options() const { return options_; }
  /// The residual function (for ceres::GradientChecker) and the current variables.
  const ceres::CostFunction& cost_function() const;
  const Eigen::VectorXd& variables() const;
  /// Current full coefficients and horizon as a trajectory.
  model::SplineTrajectory CurrentTrajectory() const;

 private:
  NtgOptions options_;
  std::unique_ptr<NtgEvaluator> evaluator_;
  struct Backend;  // the back ends and the state they share (src/solver.cpp)
  std::unique_ptr<Backend> backend_;
};

}  // namespace harrier::ntg
