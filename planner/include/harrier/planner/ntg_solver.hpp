#pragma once
// NTG solver (paper sec. 4.2, eq. 19): the problem of ocp.hpp transcribed over the
// B-spline coefficients y and solved as a nonlinear least-squares problem with an
// augmented Lagrangian for the constraints.
//
// Variables v = (free coefficients of every output, [log T if the final time is free]).
// The coefficients fixed by OcpProblem::initial_values / final_values are solved for
// (triangular systems of the clamped basis at s = 0 and s = 1), so those conditions hold
// to rounding. Residual vector r(v) (Ceres minimises 1/2 |r|^2):
//
//   initial cost:      r_0(Z(0))
//   integrated cost:   sqrt(w_i T) r_L(Z(t_i)),  i = 0..N-1 (trapezoid weights w_i on [0,1])
//   final cost:        r_f(Z(T))
//   constraints:       (v_u + v_l) / sqrt(mu) per constraint row g in [lb, ub], with
//                      v_u = max(0, lambda_u + mu (g - ub)), v_l = min(0, lambda_l + mu (g - lb))
//                      (Powell-Hestenes-Rockafellar augmented Lagrangian; an equality uses
//                      lambda + mu (g - b)); multiplier update lambda <- v_u + v_l.
//
// Outer loop: inner LM solve; multiplier update; penalty x penalty_growth when the
// violation fell by less than 4x. Converged when max violation <= constraint_tolerance
// and the inner solve converged. Multipliers are kept across Solve() calls (warm
// receding-horizon solves). Solve() never throws: failures come back as a status.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>

#include "harrier/planner/ocp.hpp"
#include "harrier/planner/spline_trajectory.hpp"

namespace harrier::planner {

enum class NtgBackend {
  kTinySolver,    // ceres::TinySolver (dense LM on the normal equations), fastest here
  kCeresProblem,  // one ceres::Problem kept alive, DENSE_NORMAL_CHOLESKY
};

struct NtgOptions {
  NtgBackend backend = NtgBackend::kTinySolver;
  double constraint_tolerance = 1e-6;  // max violation accepted, constraint units
  double initial_penalty = 10.0;       // mu at a cold start (10-100 works, ARCHITECTURE.md)
  double penalty_growth = 10.0;
  double max_penalty = 1e7;
  int max_outer_iterations = 30;
  int max_inner_iterations = 100;
  double gradient_tolerance = 1e-10;    // inner: max |J' r| (scaled, TinySolver)
  double function_tolerance = 1e-12;    // inner: |cost change| <= this * (1 + cost)
  double parameter_tolerance = 1e-10;   // inner: |dv| <= this * (|v| + this)
  bool keep_multipliers = true;         // warm Solve() keeps lambda
  bool reset_penalty = false;           // warm Solve() restarts mu at initial_penalty

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

enum class NtgStatus {
  kConverged,         // feasible to constraint_tolerance, inner solve converged
  kMaxIterations,     // outer iterations exhausted; best iterate returned
  kNumericalFailure,  // non-finite values or the inner solver failed
  kInvalidInput,      // e.g. a non-finite initial value
};
const char* ToString(NtgStatus status);

struct NtgResult {
  NtgStatus status = NtgStatus::kInvalidInput;
  std::string message;
  double cost = 0.0;           // J = phi_0 + int L + phi_f (quadrature), constraints excluded
  double max_violation = 0.0;  // max over constraint rows of the bound violation
  int outer_iterations = 0;
  int inner_iterations = 0;
  double solve_time_s = 0.0;
  double horizon_s = 0.0;      // T (optimised when the final time is free)
  SplineTrajectory trajectory;
  bool ok() const { return status == NtgStatus::kConverged; }
};

class NtgEvaluator;  // the residual/Jacobian evaluation (src/ntg_evaluator.hpp)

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

  NtgResult Solve();

  const OcpProblem& problem() const;
  const NtgOptions& options() const { return options_; }
  /// The residual function (for ceres::GradientChecker) and the current variables.
  const ceres::CostFunction& cost_function() const;
  const Eigen::VectorXd& variables() const;
  /// Current full coefficients and horizon as a trajectory.
  SplineTrajectory CurrentTrajectory() const;

 private:
  NtgOptions options_;
  std::unique_ptr<NtgEvaluator> evaluator_;
  struct Backend;
  std::unique_ptr<Backend> backend_;
};

}  // namespace harrier::planner
