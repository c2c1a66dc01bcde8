#include "harrier/planner/ntg_solver.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <stdexcept>

#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/tiny_solver.h>

#include "ntg_evaluator.hpp"

namespace harrier::planner {
namespace {

// ceres::TinySolver's function concept over the evaluator (column-major Jacobian).
struct TinyFunction {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = Eigen::Dynamic };
  const NtgEvaluator* evaluator;
  int NumResiduals() const { return evaluator->NumResiduals(); }
  int NumParameters() const { return evaluator->NumVariables(); }
  bool operator()(const double* x, double* residuals, double* jacobian) const {
    return evaluator->EvaluateColMajor(x, residuals, jacobian);
  }
};

}  // namespace

const char* ToString(NtgStatus status) {
  switch (status) {
    case NtgStatus::kConverged: return "converged";
    case NtgStatus::kMaxIterations: return "max_iterations";
    case NtgStatus::kNumericalFailure: return "numerical_failure";
    case NtgStatus::kInvalidInput: return "invalid_input";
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
  return {};
}

struct NtgSolver::Backend {
  Eigen::VectorXd v;
  // kTinySolver
  TinyFunction tiny_function{nullptr};
  ceres::TinySolver<TinyFunction> tiny;
  // kCeresProblem: one Problem alive across solves, parameters written in place.
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Options ceres_options;
};

NtgSolver::NtgSolver(OcpProblem problem, const NtgOptions& options) : options_(options) {
  std::string err = options.Validate();
  if (!err.empty()) throw std::invalid_argument("NtgSolver(): options." + err);
  err = problem.Validate();
  if (!err.empty()) throw std::invalid_argument("NtgSolver(): problem." + err);
  evaluator_ = std::make_unique<NtgEvaluator>(std::move(problem));
  evaluator_->mu = options_.initial_penalty;
  backend_ = std::make_unique<Backend>();
  backend_->v = Eigen::VectorXd::Zero(evaluator_->NumVariables());
  if (evaluator_->problem().free_final_time) {
    backend_->v(evaluator_->NumVariables() - 1) = std::log(evaluator_->problem().horizon_s);
  }
  backend_->tiny_function.evaluator = evaluator_.get();
  if (options_.backend == NtgBackend::kCeresProblem) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    backend_->problem = std::make_unique<ceres::Problem>(po);
    backend_->problem->AddResidualBlock(evaluator_.get(), nullptr, backend_->v.data());
    auto& o = backend_->ceres_options;
    o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    o.minimizer_progress_to_stdout = false;
    o.logging_type = ceres::SILENT;
    o.num_threads = 1;
    o.max_num_iterations = options_.max_inner_iterations;
    o.gradient_tolerance = options_.gradient_tolerance;
    o.function_tolerance = options_.function_tolerance;
    o.parameter_tolerance = options_.parameter_tolerance;
  }
}

NtgSolver::~NtgSolver() = default;

const OcpProblem& NtgSolver::problem() const { return evaluator_->problem(); }
const ceres::CostFunction& NtgSolver::cost_function() const { return *evaluator_; }
const Eigen::VectorXd& NtgSolver::variables() const { return backend_->v; }
SplineTrajectory NtgSolver::CurrentTrajectory() const {
  return evaluator_->Trajectory(backend_->v.data());
}

bool NtgSolver::SetInitialValues(int output, const std::vector<double>& values) {
  return evaluator_->SetInitialValues(output, values);
}
bool NtgSolver::SetFinalValues(int output, const std::vector<double>& values) {
  return evaluator_->SetFinalValues(output, values);
}

bool NtgSolver::SetHorizon(double horizon_s) {
  if (!std::isfinite(horizon_s) || !(horizon_s > 0.0)) return false;
  if (evaluator_->problem().free_final_time) {
    backend_->v(evaluator_->NumVariables() - 1) = std::log(horizon_s);
  } else {
    evaluator_->SetFixedHorizon(horizon_s);
  }
  return true;
}

bool NtgSolver::SetGuess(const std::vector<Eigen::VectorXd>& coefficients) {
  const auto& outs = evaluator_->problem().outputs;
  if (coefficients.size() != outs.size()) return false;
  for (size_t j = 0; j < outs.size(); ++j) {
    if (coefficients[j].size() != outs[j].spline.NumCoefficients() || !coefficients[j].allFinite()) {
      return false;
    }
  }
  evaluator_->SetVariablesFromCoefficients(coefficients, evaluator_->Horizon(backend_->v.data()),
                                           backend_->v.data());
  return true;
}

void NtgSolver::ShiftGuess(double dt_s) {
  const SplineTrajectory old = CurrentTrajectory();
  std::vector<Eigen::VectorXd> c(old.outputs.size());
  for (size_t j = 0; j < c.size(); ++j) {
    c[j] = evaluator_->RefitShifted(static_cast<int>(j), old, dt_s, old.horizon_s);
  }
  evaluator_->SetVariablesFromCoefficients(c, old.horizon_s, backend_->v.data());
}

void NtgSolver::ResetMultipliers() {
  evaluator_->lambda.setZero();
  evaluator_->mu = options_.initial_penalty;
}

NtgResult NtgSolver::Solve() {
  const auto start = std::chrono::steady_clock::now();
  NtgResult result;
  Backend& b = *backend_;
  NtgEvaluator& e = *evaluator_;
  auto finish = [&](NtgStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.horizon_s = e.Horizon(b.v.data());
    result.trajectory = e.Trajectory(b.v.data());
    result.solve_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  if (!b.v.allFinite()) return finish(NtgStatus::kInvalidInput, "non-finite initial guess");
  if (!options_.keep_multipliers) ResetMultipliers();
  // Multipliers carry over; the penalty restarts (a large mu from the last solve would make
  // the warm inner problem ill-conditioned).
  if (options_.reset_penalty) e.mu = options_.initial_penalty;

  Eigen::VectorXd lambda_new;
  double prev_violation = kInf;
  Eigen::VectorXd best_v = b.v;
  double best_violation = kInf;
  for (int outer = 1; outer <= options_.max_outer_iterations; ++outer) {
    result.outer_iterations = outer;
    bool inner_converged = true;
    if (options_.backend == NtgBackend::kTinySolver) {
      Eigen::VectorXd r(e.NumResiduals());
      if (!e.EvaluateColMajor(b.v.data(), r.data(), nullptr) || !r.allFinite()) {
        return finish(NtgStatus::kNumericalFailure, "non-finite residuals at the start of an inner solve");
      }
      auto& o = b.tiny.options;
      o.max_num_iterations = options_.max_inner_iterations;
      o.gradient_tolerance = options_.gradient_tolerance;
      o.parameter_tolerance = options_.parameter_tolerance;
      o.function_tolerance = options_.function_tolerance * (1.0 + 0.5 * r.squaredNorm());
      const auto& summary = b.tiny.Solve(b.tiny_function, &b.v);
      result.inner_iterations += summary.iterations;
      inner_converged = summary.status != ceres::TinySolver<TinyFunction>::HIT_MAX_ITERATIONS;
    } else {
      ceres::Solver::Summary summary;
      ceres::Solve(b.ceres_options, b.problem.get(), &summary);
      result.inner_iterations += static_cast<int>(summary.iterations.size());
      if (!summary.IsSolutionUsable()) {
        return finish(NtgStatus::kNumericalFailure, "ceres: " + summary.message);
      }
      inner_converged = summary.termination_type == ceres::CONVERGENCE;
    }
    double cost = 0.0;
    double violation = 0.0;
    if (!b.v.allFinite() || !e.Stats(b.v.data(), &cost, &violation, &lambda_new)) {
      b.v = best_v;
      return finish(NtgStatus::kNumericalFailure, "non-finite values after an inner solve");
    }
    result.cost = cost;
    result.max_violation = violation;
    if (violation <= best_violation) {
      best_violation = violation;
      best_v = b.v;
    }
    if (std::getenv("HARRIER_NTG_DEBUG") != nullptr) {
      std::fprintf(stderr, "outer %d: cost %.9g viol %.3g mu %.3g inner_conv %d its %d\n", outer, cost,
                   violation, e.mu, inner_converged ? 1 : 0, result.inner_iterations);
    }
    e.lambda = lambda_new;
    if (violation <= options_.constraint_tolerance && inner_converged) {
      return finish(NtgStatus::kConverged, "");
    }
    if (violation > 0.25 * prev_violation) {
      e.mu = std::min(e.mu * options_.penalty_growth, options_.max_penalty);
    }
    prev_violation = violation;
  }
  return finish(NtgStatus::kMaxIterations, "outer iterations exhausted: max violation " +
                                               std::to_string(result.max_violation));
}

}  // namespace harrier::planner
