#include "augmented_lagrangian.hpp"

#include <ceres/cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/tiny_solver.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "solve_context.hpp"

namespace harrier::ntg {
namespace {

// The evaluator's residuals with the augmented Lagrangian's constraint rows, as the
// ceres::CostFunction of the kCeresProblem back end and of NtgSolver::cost_function().
class AlCostFunction final : public ceres::CostFunction {
 public:
  AlCostFunction(const NtgEvaluator* evaluator, const AlMultipliers* multipliers)
      : evaluator_(evaluator), multipliers_(multipliers) {
    set_num_residuals(evaluator->NumResiduals());
    mutable_parameter_block_sizes()->push_back(evaluator->NumVariables());
    jac_scratch_.resize(evaluator->NumResiduals(), evaluator->NumVariables());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const bool want_jac = jacobians != nullptr && jacobians[0] != nullptr;
    if (!evaluator_->EvaluateAugmented(parameters[0], *multipliers_, residuals,
                                       want_jac ? jac_scratch_.data() : nullptr)) {
      return false;
    }
    if (want_jac) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          jacobians[0], num_residuals(), evaluator_->NumVariables()) = jac_scratch_;
    }
    return true;
  }

 private:
  const NtgEvaluator* evaluator_;
  const AlMultipliers* multipliers_;
  mutable Eigen::MatrixXd jac_scratch_;  // column-major, copied to ceres' row-major
};

// ceres::TinySolver's function concept over the same residuals (column-major Jacobian).
struct TinyFunction {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = Eigen::Dynamic };
  const NtgEvaluator* evaluator;
  const AlMultipliers* multipliers;
  int NumResiduals() const { return evaluator->NumResiduals(); }
  int NumParameters() const { return evaluator->NumVariables(); }
  bool operator()(const double* x, double* residuals, double* jacobian) const {
    return evaluator->EvaluateAugmented(x, *multipliers, residuals, jacobian);
  }
};

}  // namespace

double AugmentedLagrangianTerm(const Eigen::VectorXd& g, const Eigen::VectorXd& lambda,
                               const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                               double rho) {
  double sum = 0.0;
  for (int k = 0; k < g.size(); ++k) {
    if (lower(k) == upper(k)) {
      const double c = g(k) - lower(k);
      sum += lambda(k) * c + 0.5 * rho * c * c;
      continue;
    }
    // A side with v = its violation (negative inside): v (l + rho v / 2) while l + rho v > 0,
    // else -l^2 / (2 rho). (The same as (t^2 - l^2) / (2 rho), t = max(0, l + rho v),
    // without its cancellation at small rho.)
    auto side = [rho](double l, double v) {
      return l + rho * v > 0.0 ? v * (l + 0.5 * rho * v) : -l * l / (2.0 * rho);
    };
    if (std::isfinite(upper(k))) sum += side(std::max(lambda(k), 0.0), g(k) - upper(k));
    if (std::isfinite(lower(k))) sum += side(std::max(-lambda(k), 0.0), lower(k) - g(k));
  }
  return sum;
}

struct AugmentedLagrangian::Impl {
  Impl(const NtgOptions& o, const NtgEvaluator* e, Eigen::VectorXd* variables)
      : options(o), evaluator(*e), v(*variables), cost(e, &multipliers), tiny_function{e, &multipliers} {}

  /// One inner solve by TinySolver, given the iterations the budget still buys.
  /// kConverged / kMaxIterations (it hit its iteration limit), kTimeLimit (the budget buys
  /// none), kNumericalFailure (with *failure).
  NtgStatus TinyInnerSolve(const SolveContext& context, double remaining_s, double inner_s,
                           NtgResult* result, std::string* failure);
  /// One inner solve by the ceres::Problem, stopped at the budget's end.
  NtgStatus CeresInnerSolve(const SolveContext& context, double remaining_s, NtgResult* result,
                            std::string* failure);

  const NtgOptions& options;
  const NtgEvaluator& evaluator;
  Eigen::VectorXd& v;
  AlMultipliers multipliers;
  AlCostFunction cost;
  // kTinySolver
  TinyFunction tiny_function;
  ceres::TinySolver<TinyFunction> tiny;
  // kCeresProblem: one Problem alive across solves, parameters written in place.
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Options ceres_options;
};

AugmentedLagrangian::AugmentedLagrangian(const NtgOptions& options, const NtgEvaluator* evaluator,
                                         Eigen::VectorXd* v)
    : impl_(std::make_unique<Impl>(options, evaluator, v)) {
  Impl& m = *impl_;
  m.multipliers.lambda = Eigen::VectorXd::Zero(evaluator->NumConstraintRows());
  m.multipliers.mu = options.initial_penalty;
  if (options.backend != NtgBackend::kCeresProblem) return;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  m.problem = std::make_unique<ceres::Problem>(po);
  m.problem->AddResidualBlock(&m.cost, nullptr, v->data());
  auto& o = m.ceres_options;
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  o.minimizer_progress_to_stdout = false;
  o.logging_type = ceres::SILENT;
  o.num_threads = 1;
  o.max_num_iterations = options.max_inner_iterations;
  o.gradient_tolerance = options.gradient_tolerance;
  o.function_tolerance = options.function_tolerance;
  o.parameter_tolerance = options.parameter_tolerance;
}

AugmentedLagrangian::~AugmentedLagrangian() = default;

const AlMultipliers& AugmentedLagrangian::multipliers() const { return impl_->multipliers; }
Eigen::VectorXd* AugmentedLagrangian::mutable_lambda() { return &impl_->multipliers.lambda; }
const ceres::CostFunction& AugmentedLagrangian::cost_function() const { return impl_->cost; }

void AugmentedLagrangian::Reset() {
  impl_->multipliers.lambda.setZero();
  impl_->multipliers.mu = impl_->options.initial_penalty;
}

void AugmentedLagrangian::Restore(const Eigen::VectorXd& lambda, double mu) {
  impl_->multipliers.lambda = lambda;
  impl_->multipliers.mu = mu;
}

NtgStatus AugmentedLagrangian::Impl::TinyInnerSolve(const SolveContext& context, double remaining_s,
                                                    double inner_s, NtgResult* result,
                                                    std::string* failure) {
  Eigen::VectorXd r(evaluator.NumResiduals());
  if (!evaluator.EvaluateAugmented(v.data(), multipliers, r.data(), nullptr) || !r.allFinite()) {
    *failure = "non-finite residuals at the start of an inner solve";
    return NtgStatus::kNumericalFailure;
  }
  auto& o = tiny.options;
  o.max_num_iterations = options.max_inner_iterations;
  if (context.budget_s > 0.0) {
    // TinySolver cannot be interrupted: give it the iterations the budget still buys,
    // at the rate measured so far (before any: twice one Jacobian evaluation).
    double per_iteration_s = 0.0;
    if (result->inner_iterations > 0) {
      per_iteration_s = inner_s / result->inner_iterations;
    } else {
      const auto t = std::chrono::steady_clock::now();
      Eigen::MatrixXd jac(evaluator.NumResiduals(), evaluator.NumVariables());
      evaluator.EvaluateAugmented(v.data(), multipliers, r.data(), jac.data());
      per_iteration_s = 2.0 * SecondsSince(t);
    }
    const double affordable = remaining_s / std::max(per_iteration_s, 1e-9);
    if (affordable < 1.0) return NtgStatus::kTimeLimit;
    o.max_num_iterations = static_cast<int>(std::min<double>(o.max_num_iterations, affordable));
  }
  o.gradient_tolerance = options.gradient_tolerance;
  o.parameter_tolerance = options.parameter_tolerance;
  o.function_tolerance = options.function_tolerance * (1.0 + 0.5 * r.squaredNorm());
  const auto& summary = tiny.Solve(tiny_function, &v);
  result->inner_iterations += summary.iterations;
  return summary.status != ceres::TinySolver<TinyFunction>::HIT_MAX_ITERATIONS ? NtgStatus::kConverged
                                                                              : NtgStatus::kMaxIterations;
}

NtgStatus AugmentedLagrangian::Impl::CeresInnerSolve(const SolveContext& context, double remaining_s,
                                                     NtgResult* result, std::string* failure) {
  ceres::Solver::Summary summary;
  ceres_options.max_solver_time_in_seconds = context.budget_s > 0.0 ? remaining_s : 1e9;
  ceres::Solve(ceres_options, problem.get(), &summary);
  result->inner_iterations += static_cast<int>(summary.iterations.size());
  if (!summary.IsSolutionUsable()) {
    *failure = "ceres: " + summary.message;
    return NtgStatus::kNumericalFailure;
  }
  return summary.termination_type == ceres::CONVERGENCE ? NtgStatus::kConverged : NtgStatus::kMaxIterations;
}

NtgResult AugmentedLagrangian::Solve(const SolveContext& context, double constraint_tolerance) {
  Impl& m = *impl_;
  const NtgOptions& options = m.options;
  NtgResult result;
  auto finish = [&](NtgStatus status, std::string message) {
    context.Finish(m.evaluator, m.v, status, std::move(message), &result);
    return result;
  };
  // Multipliers carry over; the penalty restarts (a large mu from the last solve would make
  // the warm inner problem ill-conditioned).
  if (options.reset_penalty) m.multipliers.mu = options.initial_penalty;

  Eigen::VectorXd lambda_new;
  double prev_violation = kInf;
  Eigen::VectorXd best_v = m.v;
  double best_violation = kInf;
  const double budget_s = context.budget_s;
  double inner_s = 0.0;  // time in inner solves, for their measured cost per iteration
  auto time_limit = [&]() {
    return finish(NtgStatus::kTimeLimit, "time limit of " + std::to_string(budget_s) +
                                             " s: max violation " + std::to_string(result.max_violation));
  };
  for (int outer = 1; outer <= options.max_outer_iterations; ++outer) {
    const double remaining_s = budget_s - SecondsSince(context.start);
    if (budget_s > 0.0 && remaining_s <= 0.0) return time_limit();
    result.outer_iterations = outer;
    const auto inner_start = std::chrono::steady_clock::now();
    std::string failure;
    const NtgStatus inner = options.backend != NtgBackend::kCeresProblem
                                ? m.TinyInnerSolve(context, remaining_s, inner_s, &result, &failure)
                                : m.CeresInnerSolve(context, remaining_s, &result, &failure);
    if (inner == NtgStatus::kTimeLimit) return time_limit();
    if (inner == NtgStatus::kNumericalFailure) return finish(inner, std::move(failure));
    const bool inner_converged = inner == NtgStatus::kConverged;
    inner_s += SecondsSince(inner_start);
    double cost = 0.0;
    double violation = 0.0;
    if (!m.v.allFinite() || !m.evaluator.Stats(m.v.data(), m.multipliers, &cost, &violation, &lambda_new)) {
      m.v = best_v;
      return finish(NtgStatus::kNumericalFailure, "non-finite values after an inner solve");
    }
    result.cost = cost;
    result.max_violation = violation;
    if (violation <= best_violation) {
      best_violation = violation;
      best_v = m.v;
    }
    m.multipliers.lambda = lambda_new;
    if (violation <= constraint_tolerance && inner_converged) {
      return finish(NtgStatus::kConverged, "");
    }
    if (violation > 0.25 * prev_violation) {
      m.multipliers.mu = std::min(m.multipliers.mu * options.penalty_growth, options.max_penalty);
    }
    prev_violation = violation;
  }
  return finish(NtgStatus::kMaxIterations, "outer iterations exhausted: max violation " +
                                               std::to_string(result.max_violation));
}

}  // namespace harrier::ntg
