// NtgSolver: the facade over the back ends (harrier/ntg/solver.hpp). Each solve gets a
// SolveContext (its start and budget) and goes to one back end: the SQP iterations
// (sqp_iteration.cpp) with the augmented Lagrangian (augmented_lagrangian.cpp) for their
// cold start and fallback, least squares (least_squares.cpp) when there are no constraint
// rows, or the augmented Lagrangian alone. Real-time iterations are real_time.cpp.
#include "harrier/ntg/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>

#include "augmented_lagrangian.hpp"
#include "evaluator.hpp"
#include "least_squares.hpp"
#include "real_time.hpp"
#include "solve_context.hpp"
#include "sqp_iteration.hpp"

namespace harrier::ntg {

const char* ToString(NtgStatus status) {
  switch (status) {
    case NtgStatus::kConverged: return "converged";
    case NtgStatus::kMaxIterations: return "max_iterations";
    case NtgStatus::kNumericalFailure: return "numerical_failure";
    case NtgStatus::kInvalidInput: return "invalid_input";
    case NtgStatus::kTimeLimit: return "time_limit";
  }
  return "unknown";
}

std::string NtgOptions::Validate() const {
  auto bad = [](const char* field, double v, const char* rule) {
    return std::string(field) + " = " + std::to_string(v) + ": " + rule;
  };
  if (!(constraint_tolerance > 0.0)) return bad("constraint_tolerance", constraint_tolerance, "must be > 0");
  if (!(initial_penalty > 0.0)) return bad("initial_penalty", initial_penalty, "must be > 0");
  if (!(penalty_growth >= 1.0)) return bad("penalty_growth", penalty_growth, "must be >= 1");
  if (!(max_penalty >= initial_penalty)) return bad("max_penalty", max_penalty, "must be >= initial_penalty");
  if (max_outer_iterations < 1) return bad("max_outer_iterations", max_outer_iterations, "must be >= 1");
  if (max_inner_iterations < 1) return bad("max_inner_iterations", max_inner_iterations, "must be >= 1");
  if (!(gradient_tolerance >= 0.0)) return bad("gradient_tolerance", gradient_tolerance, "must be >= 0");
  if (!(function_tolerance >= 0.0)) return bad("function_tolerance", function_tolerance, "must be >= 0");
  if (!(parameter_tolerance >= 0.0)) return bad("parameter_tolerance", parameter_tolerance, "must be >= 0");
  if (sqp_max_iterations < 1) return bad("sqp_max_iterations", sqp_max_iterations, "must be >= 1");
  if (!(sqp_step_tolerance > 0.0)) return bad("sqp_step_tolerance", sqp_step_tolerance, "must be > 0");
  if (!(sqp_cold_start_al_tolerance >= 0.0)) return bad("sqp_cold_start_al_tolerance", sqp_cold_start_al_tolerance, "must be >= 0");
  if (!(sqp_function_tolerance > 0.0)) return bad("sqp_function_tolerance", sqp_function_tolerance, "must be > 0");
  if (!(sqp_damping > 0.0) || !std::isfinite(sqp_damping)) return bad("sqp_damping", sqp_damping, "must be finite and > 0");
  if (!(max_solve_time_s >= 0.0) || !std::isfinite(max_solve_time_s)) {
    return bad("max_solve_time_s", max_solve_time_s, "must be finite and >= 0 (0 = no limit)");
  }
  return {};
}

// The back ends and the state they share.
struct NtgSolver::Backend {
  Backend(const NtgOptions& o, NtgEvaluator* e)
      : options(o), evaluator(*e), state(*e), al(o, e, &state.v), rti(o, e, &state, al.mutable_lambda()) {}

  NtgResult Solve(const SolveContext& context);
  /// kSqp: a cold start by the augmented Lagrangian, the SQP iterations and, when they
  /// fail, the augmented Lagrangian as the fallback.
  NtgResult SolveSqp(const SolveContext& context);
  void ResetMultipliers();

  const NtgOptions& options;
  const NtgEvaluator& evaluator;
  SolverState state;
  AugmentedLagrangian al;  // owns the multipliers and the penalty
  RealTimeIteration rti;
};

NtgSolver::NtgSolver(OcpProblem problem, const NtgOptions& options) : options_(options) {
  std::string err = options.Validate();
  if (!err.empty()) throw std::invalid_argument("NtgSolver(): options." + err);
  err = problem.Validate();
  if (!err.empty()) throw std::invalid_argument("NtgSolver(): problem." + err);
  evaluator_ = std::make_unique<NtgEvaluator>(std::move(problem));
  if (!evaluator_->hint_error().empty()) {
    throw std::invalid_argument("NtgSolver(): problem." + evaluator_->hint_error());
  }
  backend_ = std::make_unique<Backend>(options_, evaluator_.get());
}

NtgSolver::~NtgSolver() = default;

const OcpProblem& NtgSolver::problem() const { return evaluator_->problem(); }

bool NtgSolver::Measure(double* cost, double* max_violation) const {
  Eigen::VectorXd lambda_new;
  return evaluator_->Stats(backend_->state.v.data(), backend_->al.multipliers(), cost, max_violation,
                           &lambda_new);
}
const ceres::CostFunction& NtgSolver::cost_function() const { return backend_->al.cost_function(); }
const Eigen::VectorXd& NtgSolver::variables() const { return backend_->state.v; }
model::SplineTrajectory NtgSolver::CurrentTrajectory() const {
  return evaluator_->Trajectory(backend_->state.v.data());
}

bool NtgSolver::SetInitialValues(int output, const std::vector<double>& values) {
  backend_->rti.Discard();
  return evaluator_->SetInitialValues(output, values);
}
bool NtgSolver::SetFinalValues(int output, const std::vector<double>& values) {
  backend_->rti.Discard();
  return evaluator_->SetFinalValues(output, values);
}

bool NtgSolver::SetHorizon(double horizon_s) {
  backend_->rti.Discard();
  if (!std::isfinite(horizon_s) || !(horizon_s > 0.0)) return false;
  if (evaluator_->problem().free_final_time) {
    backend_->state.v(evaluator_->NumVariables() - 1) = std::log(horizon_s);
  } else {
    evaluator_->SetFixedHorizon(horizon_s);
  }
  return true;
}

bool NtgSolver::SetGuess(const std::vector<Eigen::VectorXd>& coefficients) {
  backend_->rti.Discard();
  const auto& outs = evaluator_->problem().outputs;
  if (coefficients.size() != outs.size()) return false;
  for (size_t j = 0; j < outs.size(); ++j) {
    if (coefficients[j].size() != outs[j].spline.NumCoefficients() || !coefficients[j].allFinite()) {
      return false;
    }
  }
  Eigen::VectorXd& v = backend_->state.v;
  evaluator_->SetVariablesFromCoefficients(coefficients, evaluator_->Horizon(v.data()), v.data());
  return true;
}

void NtgSolver::ShiftGuess(double dt_s) {
  backend_->rti.Discard();
  const model::SplineTrajectory old = CurrentTrajectory();
  std::vector<Eigen::VectorXd> c(old.outputs.size());
  for (size_t j = 0; j < c.size(); ++j) {
    c[j] = evaluator_->RefitShifted(static_cast<int>(j), old, dt_s, old.horizon_s);
  }
  evaluator_->SetVariablesFromCoefficients(c, old.horizon_s, backend_->state.v.data());
}

NtgSolver::Snapshot NtgSolver::Save() const {
  const SolverState& state = backend_->state;
  const AlMultipliers& m = backend_->al.multipliers();
  return Snapshot{state.v, m.lambda, m.mu, state.sqp_active, state.cold};
}

void NtgSolver::Restore(const Snapshot& s) {
  backend_->rti.Discard();
  SolverState& state = backend_->state;
  if (s.v.size() != state.v.size() || s.lambda.size() != backend_->al.multipliers().lambda.size()) return;
  state.v = s.v;  // same size: in place (a ceres::Problem holds this memory)
  backend_->al.Restore(s.lambda, s.mu);
  state.sqp_active = s.sqp_active;
  state.cold = s.cold;
}

void NtgSolver::ResetMultipliers() { backend_->ResetMultipliers(); }

void NtgSolver::Backend::ResetMultipliers() {
  rti.Discard();
  state.sqp_active.clear();
  state.cold = true;
  al.Reset();
}

NtgResult NtgSolver::Solve(double max_solve_time_s) {
  const auto start = std::chrono::steady_clock::now();
  const double budget_s = std::isfinite(max_solve_time_s) ? std::max(0.0, max_solve_time_s) : 0.0;
  return backend_->Solve(SolveContext{start, budget_s});
}

NtgResult NtgSolver::Solve() {
  const auto start = std::chrono::steady_clock::now();
  return backend_->Solve(SolveContext{start, options_.max_solve_time_s});
}

NtgSolver::RealTimePreparation NtgSolver::PrepareRealTimeIteration() { return backend_->rti.Prepare(); }

NtgResult NtgSolver::FeedbackRealTimeIteration(const std::vector<std::vector<double>>& initial_values) {
  return backend_->rti.Feedback(initial_values);
}

NtgResult NtgSolver::Backend::Solve(const SolveContext& context) {
  rti.Discard();
  try {
    if (!state.v.allFinite()) {
      NtgResult result;
      context.Finish(evaluator, state.v, NtgStatus::kInvalidInput, "non-finite initial guess", &result);
      return result;
    }
    if (options.backend == NtgBackend::kSqp) return SolveSqp(context);
    if (!options.keep_multipliers) ResetMultipliers();
    return al.Solve(context, options.constraint_tolerance);
  } catch (const std::exception& ex) {  // e.g. std::bad_alloc: reported, never thrown
    NtgResult result;
    result.status = NtgStatus::kNumericalFailure;
    result.message = std::string("exception: ") + ex.what();
    result.horizon_s = evaluator.Horizon(state.v.data());
    result.trajectory = evaluator.Trajectory(state.v.data());
    return result;
  }
}

NtgResult NtgSolver::Backend::SolveSqp(const SolveContext& context) {
  if (evaluator.NumConstraintRows() == 0) return SolveLeastSquares(options, context, evaluator, &state);
  if (!options.keep_multipliers) ResetMultipliers();
  NtgResult al_result;  // the cold start's, for its iteration counts
  if (state.cold && options.sqp_cold_start_al_tolerance > 0.0) {
    // Cold start: a loose augmented Lagrangian solve first. Its penalty path finds the
    // basin the AL back end finds (from a poor guess the SQP can converge to another,
    // worse local minimum), and its multipliers seed the second-order model.
    al_result = al.Solve(context, std::max(options.constraint_tolerance, options.sqp_cold_start_al_tolerance));
    // Out of time already: the next Solve() is a cold start again, from this iterate.
    if (al_result.status == NtgStatus::kTimeLimit) return al_result;
    if (al_result.status == NtgStatus::kNumericalFailure) ResetMultipliers();
  }
  state.cold = false;
  NtgResult result;
  std::string failure;
  const NtgStatus status =
      SqpIteration(options, context, evaluator, &state, al.mutable_lambda(), &result).Run(&failure);
  if (status == NtgStatus::kNumericalFailure) {  // at the guess
    context.Finish(evaluator, state.v, status, failure, &result);
    return result;
  }
  result.outer_iterations += al_result.outer_iterations;
  result.inner_iterations += al_result.inner_iterations;
  if (status == NtgStatus::kConverged) {
    context.Finish(evaluator, state.v, status, "", &result);
    return result;
  }
  if (status == NtgStatus::kTimeLimit || !options.sqp_fallback) {
    context.Finish(evaluator, state.v, status,
                   failure + ": max violation " + std::to_string(result.max_violation), &result);
    return result;
  }
  // Fallback: the augmented Lagrangian from the SQP's last iterate, with the multipliers
  // and penalty reset (the QP multipliers of a failed SQP are no guide).
  ResetMultipliers();
  NtgResult fallback = al.Solve(context, options.constraint_tolerance);
  fallback.outer_iterations += result.outer_iterations;
  fallback.inner_iterations += result.inner_iterations;
  fallback.message = "sqp: " + failure + "; augmented Lagrangian fallback" +
                     (fallback.message.empty() ? "" : ": " + fallback.message);
  return fallback;
}

}  // namespace harrier::ntg
