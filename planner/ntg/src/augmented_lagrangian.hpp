#pragma once
// Internal: the augmented Lagrangian back end (NtgBackend::kTinySolver, kCeresProblem; the
// SQP's cold start and fallback), described in harrier/ntg/solver.hpp. It owns the
// multipliers and the penalty; the SQP back end writes its QP multipliers into the same
// vector (mutable_lambda()), so that either back end warm-starts the other.
#include <Eigen/Core>
#include <memory>

#include "evaluator.hpp"
#include "harrier/ntg/solver.hpp"

namespace ceres {
class CostFunction;
}

namespace harrier::ntg {

struct SolveContext;

/// The constraint part of the PHR augmented Lagrangian, sum_k psi_k(g_k), for rows
/// lower <= g <= upper and multipliers lambda (grad J + G' lambda = 0: lambda > 0 pushes
/// on the upper bound). An equality row gives lambda c + rho c^2 / 2, c = g - b; an
/// inequality side (max(0, lambda_side + rho viol_side)^2 - lambda_side^2) / (2 rho). A row
/// whose lower and upper bounds are the same infinity is refused by OcpProblem::Validate.
double AugmentedLagrangianTerm(const Eigen::VectorXd& g, const Eigen::VectorXd& lambda,
                               const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                               double rho);

class AugmentedLagrangian {
 public:
  /// Over the variables *v, which must keep their address (a ceres::Problem holds it).
  /// Multipliers zero, penalty options.initial_penalty.
  AugmentedLagrangian(const NtgOptions& options, const NtgEvaluator* evaluator, Eigen::VectorXd* v);
  ~AugmentedLagrangian();
  AugmentedLagrangian(const AugmentedLagrangian&) = delete;
  AugmentedLagrangian& operator=(const AugmentedLagrangian&) = delete;

  /// Outer iterations from *v until max violation <= constraint_tolerance with a converged
  /// inner solve, within the context's budget. The multipliers carry over (the caller
  /// resets them when options.keep_multipliers is off); the penalty restarts when
  /// options.reset_penalty is set.
  NtgResult Solve(const SolveContext& context, double constraint_tolerance);

  const AlMultipliers& multipliers() const;
  Eigen::VectorXd* mutable_lambda();
  /// Multipliers zero, penalty options.initial_penalty.
  void Reset();
  void Restore(const Eigen::VectorXd& lambda, double mu);
  /// The residuals with the augmented Lagrangian's constraint rows at the current
  /// multipliers and penalty, as a ceres::CostFunction of the variables.
  const ceres::CostFunction& cost_function() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace harrier::ntg
