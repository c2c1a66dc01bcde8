#include "solve_context.hpp"

#include <cmath>

#include "evaluator.hpp"

namespace harrier::ntg {

void SolveContext::Finish(const NtgEvaluator& e, const Eigen::VectorXd& v, NtgStatus status,
                          std::string message, NtgResult* result) const {
  result->status = status;
  result->message = std::move(message);
  result->horizon_s = e.Horizon(v.data());
  result->trajectory = e.Trajectory(v.data());
  result->solve_time_s = SecondsSince(start);
}

SolverState::SolverState(const NtgEvaluator& e) {
  v = Eigen::VectorXd::Zero(e.NumVariables());
  if (e.problem().free_final_time) v(e.NumVariables() - 1) = std::log(e.problem().horizon_s);
  e.ConstraintBounds(&lower, &upper);
  for (int k = 0; k < lower.size(); ++k) {
    if (lower(k) == upper(k)) {
      eq_rows.push_back(k);
      continue;
    }
    if (std::isfinite(lower(k))) in_rows.emplace_back(k, 1.0);
    if (std::isfinite(upper(k))) in_rows.emplace_back(k, -1.0);
  }
  const int m = e.NumResiduals();
  const int n = e.NumVariables();
  res.resize(m);
  res_trial.resize(m);
  jac.resize(m, n);
  jac_trial.resize(m, n);
}

}  // namespace harrier::ntg
