#include "least_squares.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>
#include <utility>

#include "evaluator.hpp"
#include "levenberg_marquardt.hpp"
#include "solve_context.hpp"

namespace harrier::ntg {

// No constraint rows: J = 1/2 |r|^2 alone, solved by Levenberg-Marquardt on the
// Gauss-Newton model (the damping and its update as ceres::TinySolver's) with the SQP's
// stopping rules. No AL prefix (there is nothing to penalise) and no Lagrangian curvature:
// the residuals' second-order part would cost one Jacobian per nonlinear flat entry and
// point, several times an iteration's work, where Gauss-Newton already converges fast.
NtgResult SolveLeastSquares(const NtgOptions& options, const SolveContext& context,
                            const NtgEvaluator& e, SolverState* state) {
  SolverState& b = *state;
  NtgResult result;
  auto finish = [&](NtgStatus status, std::string message) {
    context.Finish(e, b.v, status, std::move(message), &result);
    return result;
  };
  b.cold = false;
  const int n = e.NumVariables();
  auto evaluate = [&](const Eigen::VectorXd& v, Eigen::VectorXd* r, Eigen::MatrixXd* jac) {
    return e.EvaluateColMajor(v.data(), r->data(), jac ? jac->data() : nullptr) && r->allFinite() &&
           (jac == nullptr || jac->allFinite());
  };
  if (!evaluate(b.v, &b.res, &b.jac)) return finish(NtgStatus::kNumericalFailure, "non-finite residuals at the guess");
  Eigen::MatrixXd jtj(n, n), h(n, n);
  Eigen::VectorXd g(n), d(n), v_trial(n);
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  double cost = 0.5 * b.res.squaredNorm();
  double damping = options.sqp_damping;
  double growth = 2.0;
  bool relinearise = true;
  const double budget_s = context.budget_s;
  for (int it = 1; it <= options.sqp_max_iterations; ++it) {
    if (budget_s > 0.0 && SecondsSince(context.start) >= budget_s) {
      result.cost = cost;
      return finish(NtgStatus::kTimeLimit, "time limit of " + std::to_string(budget_s) +
                                               " s at least-squares iteration " + std::to_string(it));
    }
    result.outer_iterations = it;
    if (relinearise) {
      jtj.setZero();
      jtj.selfadjointView<Eigen::Lower>().rankUpdate(b.jac.transpose());
      jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
      g.noalias() = b.jac.transpose() * b.res;
      relinearise = false;
    }
    result.cost = cost;
    if (g.lpNorm<Eigen::Infinity>() <= options.gradient_tolerance) return finish(NtgStatus::kConverged, "");
    h = jtj;
    h.diagonal() += damping * MarquardtScale(jtj);
    llt.compute(h);
    if (llt.info() != Eigen::Success) return finish(NtgStatus::kNumericalFailure, "singular Gauss-Newton model");
    d = -llt.solve(g);
    const double pred = -(g.dot(d) + 0.5 * d.dot(jtj * d));  // predicted decrease of J
    if (damping <= 1.0 && (d.lpNorm<Eigen::Infinity>() <= options.sqp_step_tolerance * (1.0 + b.v.lpNorm<Eigen::Infinity>()) ||
                           pred <= options.sqp_function_tolerance * (1.0 + cost))) {
      return finish(NtgStatus::kConverged, "");
    }
    // With its Jacobian: nearly every Levenberg-Marquardt step is accepted.
    v_trial = b.v + d;
    const bool ok = evaluate(v_trial, &b.res_trial, &b.jac_trial);
    const double cost_trial = ok ? 0.5 * b.res_trial.squaredNorm() : kInf;
    const double ratio = (cost - cost_trial) / std::max(pred, 1e-300);
    if (ok && ratio > 1e-4) {
      b.v = v_trial;  // in place (a ceres::Problem holds this memory)
      b.res.swap(b.res_trial);
      b.jac.swap(b.jac_trial);
      cost = cost_trial;
      relinearise = true;
      damping = DampingAfterAcceptedStep(damping, ratio);
      growth = 2.0;
    } else {
      damping *= growth;
      growth *= 2.0;
      if (damping >= 1e8) return finish(NtgStatus::kMaxIterations, "no acceptable step at least-squares iteration " + std::to_string(it));
    }
  }
  return finish(NtgStatus::kMaxIterations, "least-squares iterations exhausted");
}

}  // namespace harrier::ntg
