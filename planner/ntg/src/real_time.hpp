#pragma once
// Internal: real-time iterations of NtgSolver (PrepareRealTimeIteration and
// FeedbackRealTimeIteration, described in harrier/ntg/solver.hpp): one SQP iteration
// (sqp_iteration.hpp) split at its QP, kept between the two phases.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "harrier/ntg/solver.hpp"

namespace harrier::ntg {

class NtgEvaluator;
class SqpIteration;
struct SolverState;

class RealTimeIteration {
 public:
  /// Over the solver's evaluator, state and multipliers (which outlive this).
  RealTimeIteration(const NtgOptions& options, NtgEvaluator* evaluator, SolverState* state,
                    Eigen::VectorXd* multipliers);
  ~RealTimeIteration();
  RealTimeIteration(const RealTimeIteration&) = delete;
  RealTimeIteration& operator=(const RealTimeIteration&) = delete;

  NtgSolver::RealTimePreparation Prepare();
  NtgResult Feedback(const std::vector<std::vector<double>>& initial_values);
  /// Forgets a preparation (any other call on the solver makes it stale).
  void Discard();

 private:
  const NtgOptions& options_;
  NtgEvaluator& evaluator_;
  SolverState& state_;
  Eigen::VectorXd& multipliers_;
  std::unique_ptr<SqpIteration> prepared_;  // a prepared iteration
  NtgResult result_;                        // its counters
  Eigen::VectorXd initial_values_;          // the initial values it was prepared at
};

}  // namespace harrier::ntg
