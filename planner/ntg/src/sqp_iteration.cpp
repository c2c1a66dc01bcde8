#include "sqp_iteration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "augmented_lagrangian.hpp"
#include "evaluator.hpp"
#include "levenberg_marquardt.hpp"

namespace harrier::ntg {

SqpIteration::SqpIteration(const NtgOptions& options, const SolveContext& context,
                           const NtgEvaluator& evaluator, SolverState* state,
                           Eigen::VectorXd* multipliers, NtgResult* result)
    : options_(options),
      context_(context),
      e_(evaluator),
      b_(*state),
      lambda_(*multipliers),
      result_(result),
      n_(e_.NumVariables()),
      m_r_(e_.NumCostResiduals()),
      m_g_(e_.NumConstraintRows()),
      n_eq_(static_cast<int>(b_.eq_rows.size())),
      n_in_(static_cast<int>(b_.in_rows.size())),
      damping_(options_.sqp_damping),
      jtj_(n_, n_),
      h_model_(n_, n_),
      curvature_(n_, n_),
      a_eq_(n_eq_, n_),
      a_in_(n_in_, n_),
      q_(n_),
      scale_(n_),
      g_(m_g_),
      h_(n_, n_),
      q_qp_(n_),
      b_eq_(n_eq_),
      b_in_(n_in_),
      h_damped_(n_, n_),
      h_eq_(n_, n_),
      q_eq_(n_) {}

NtgStatus SqpIteration::Run(std::string* failure) {
  if (!Evaluate(b_.v, &b_.res, &b_.jac)) {
    *failure = "non-finite residuals at the guess";
    return NtgStatus::kNumericalFailure;
  }
  now_ = Stats(b_.res);
  NtgStatus status = NtgStatus::kMaxIterations;
  *failure = "SQP iterations exhausted";
  const double budget_s = context_.budget_s;
  for (int it = 1; it <= options_.sqp_max_iterations; ++it) {
    if (budget_s > 0.0 && SecondsSince(context_.start) >= budget_s) {
      *failure = "time limit of " + std::to_string(budget_s) + " s at SQP iteration " +
                 std::to_string(it);
      status = NtgStatus::kTimeLimit;
      break;
    }
    result_->outer_iterations = it;
    if (relinearise_) Linearise();
    BuildQp();
    if (!SolveQp()) {
      if (qp_.timed_out) {
        *failure = "time limit of " + std::to_string(budget_s) + " s inside the QP of SQP iteration " +
                   std::to_string(it);
        status = NtgStatus::kTimeLimit;
        break;
      }
      *failure = "QP infeasible or singular at SQP iteration " + std::to_string(it);
      break;
    }
    TakeMultipliers();
    const Eigen::VectorXd& d = qp_.x;
    pred_ = -(q_.dot(d) + 0.5 * d.dot(h_model_ * d));  // predicted decrease of J
    HARRIER_SQP_TRACE("it %d cost %.9g viol %.3g |d| %.3g pred %.3g u %.3g act %zu qpit %d\n", it, now_.cost, now_.max_viol, d.lpNorm<Eigen::Infinity>(), pred_, damping_, b_.sqp_active.size(), qp_.iterations);
    if (Converged()) {
      HARRIER_SQP_TRACE("CONVERGED %d its %.0f us\n", it, 1e6 * SecondsSince(context_.start));
      status = NtgStatus::kConverged;
      failure->clear();
      break;
    }
    UpdatePenalties();
    bool full_step = false;
    const bool accepted = LineSearch(&full_step);
    HARRIER_SQP_TRACE("  accepted %d full %d ratio %.3g rho %.3g\n", accepted ? 1 : 0, full_step ? 1 : 0, ratio_, rho_);
    if (!UpdateDamping(accepted, full_step)) {
      *failure = "no acceptable step at SQP iteration " + std::to_string(it);
      break;
    }
  }
  if (status != NtgStatus::kConverged) HARRIER_SQP_TRACE("FAIL %s\n", failure->c_str());
  result_->cost = now_.cost;
  result_->max_violation = now_.max_viol;
  return status;
}


SqpIteration::Point SqpIteration::Stats(const Eigen::VectorXd& res) const {
  Point p;
  p.cost = 0.5 * res.head(m_r_).squaredNorm();
  for (int k = 0; k < m_g_; ++k) {
    const double g = res(m_r_ + k);
    const double viol = std::max({0.0, g - b_.upper(k), b_.lower(k) - g});
    p.max_viol = std::max(p.max_viol, viol);
    p.l1 += viol;
  }
  return p;
}

bool SqpIteration::Evaluate(const Eigen::VectorXd& v, Eigen::VectorXd* res,
                                       Eigen::MatrixXd* jac) const {
  return e_.EvaluateColMajor(v.data(), res->data(), jac->data()) && res->allFinite() &&
         jac->allFinite();
}

bool SqpIteration::EvaluateValues(const Eigen::VectorXd& v, Eigen::VectorXd* res) const {
  return e_.EvaluateColMajor(v.data(), res->data(), nullptr) && res->allFinite();
}

// J'J, J'r and the QP's constraint rows at the iterate, and the model h_model.
void SqpIteration::Linearise() {
  const auto jr = b_.jac.topRows(m_r_);
  const auto jg = b_.jac.bottomRows(m_g_);
  // J'J: the symmetric rank update computes one triangle (half the product's work).
  jtj_.setZero();
  jtj_.selfadjointView<Eigen::Lower>().rankUpdate(jr.transpose());
  jtj_.triangularView<Eigen::StrictlyUpper>() = jtj_.transpose();
  scale_ = MarquardtScale(jtj_);
  q_.noalias() = jr.transpose() * b_.res.head(m_r_);
  for (int i = 0; i < n_eq_; ++i) a_eq_.row(i) = jg.row(b_.eq_rows[i]);
  for (int i = 0; i < n_in_; ++i) a_in_.row(i) = b_.in_rows[i].second * jg.row(b_.in_rows[i].first);
  g_ = b_.res.tail(m_g_);
  relinearise_ = false;
  h_model_ = jtj_;
  // Second-order model only with multipliers of a sensible size (far from a solution,
  // nearly inconsistent linearisations give huge ones): else Gauss-Newton.
  // Near convergence (last step below 1e-3 (1 + |v|)) the previous S is reused: it
  // is a model only, and the differencing is a third of an iteration.
  const bool reuse = use_curvature_ && last_step_ < 1e-3 * (1.0 + b_.v.lpNorm<Eigen::Infinity>());
  use_curvature_ =
      options_.sqp_second_order &&
      lambda_.lpNorm<Eigen::Infinity>() <= 1e2 * (1.0 + q_.lpNorm<Eigen::Infinity>()) &&
      (reuse || e_.LagrangianCurvature(b_.v.data(), lambda_, &curvature_));
  if (use_curvature_) h_model_ += curvature_;
}

// QP right-hand sides for constraint values g (g = g(v), or g(v + d) - G d for the
// second-order correction).
void SqpIteration::FillRhs(const Eigen::VectorXd& g) {
  for (int i = 0; i < n_eq_; ++i) b_eq_(i) = b_.lower(b_.eq_rows[i]) - g(b_.eq_rows[i]);
  for (int i = 0; i < n_in_; ++i) {
    const auto [row, sign] = b_.in_rows[i];
    b_in_(i) = sign > 0 ? b_.lower(row) - g(row) : g(row) - b_.upper(row);
  }
}

// The damped model, the right-hand sides and the warm start; then positive definite.
void SqpIteration::BuildQp() {
  h_ = h_model_;
  h_.diagonal() += damping_ * scale_;
  FillRhs(g_);
  active_ = b_.sqp_active;
  q_qp_ = q_;
  sigma_ = 0.0;
  augmented_.clear();
  sigma_base_ = 0.0;
  sigma_eq_ = 0.0;
  if (use_curvature_) Convexify();
}

// The QP needs a positive definite H, the Lagrangian's Hessian is only positive on the
// equalities' null space near a regular minimum. Adding 1/2 sigma |A_eq d - b_eq|^2
// changes neither the QP's solution nor its multipliers; if that is not enough, the
// iteration is Gauss-Newton (or, with sqp_indefinite_gauss_newton off, clipped).
void SqpIteration::Convexify() {
  sigma_base_ = 1e2 * (1.0 + h_model_.diagonal().maxCoeff());
  h_damped_ = h_;
  bool pd = Eigen::LLT<Eigen::MatrixXd>(h_).info() == Eigen::Success;
  if (!pd && n_eq_ > 0) pd = Augment({});
  h_eq_ = h_;
  q_eq_ = q_qp_;
  sigma_eq_ = sigma_;
  // With bounds active the Hessian need only be positive on the null space of the
  // equalities and those bounds: their rows join the sigma term, which is exact while
  // the QP keeps them active (checked after the QP).
  if (!pd && options_.sqp_augment_active_bounds && !active_.empty()) {
    pd = Augment(active_);
    if (pd) {
      augmented_ = active_;
    } else {
      UseEqModel();
    }
  }
  if (!pd && options_.sqp_indefinite_gauss_newton) {
    // This iteration's model is Gauss-Newton (positive definite with the damping):
    // a clipped Lagrangian Hessian can be a worse model than none (docs/ntg.md).
    h_model_ = jtj_;
    h_ = jtj_;
    h_.diagonal() += damping_ * scale_;
    q_qp_ = q_;
    sigma_ = 0.0;
    use_curvature_ = false;
  } else if (!pd) {
    Clip(&h_);
  }
}

// The sigma term 1/2 sigma sum_k |a_k'd - b_k|^2 / |a_k|^2 over the equalities and the
// bound rows `rows`: its quadratic part is added to h by Augment(), its linear part is
// q - sigma sum_k b_k a_k / |a_k|^2 (also for the second-order correction's b).
Eigen::VectorXd SqpIteration::SigmaLinear(const std::vector<int>& rows, double sigma) const {
  Eigen::VectorXd out = q_;
  if (sigma == 0.0) return out;
  for (int i = 0; i < n_eq_; ++i) {
    out.noalias() -= sigma / std::max(1e-12, a_eq_.row(i).squaredNorm()) * b_eq_(i) * a_eq_.row(i).transpose();
  }
  for (const int i : rows) {
    out.noalias() -= sigma / std::max(1e-12, a_in_.row(i).squaredNorm()) * b_in_(i) * a_in_.row(i).transpose();
  }
  return out;
}

// h = h_damped + the sigma term for `rows`, sigma = base, 100 base, 1e4 base until the
// Cholesky factorisation succeeds.
bool SqpIteration::Augment(const std::vector<int>& rows) {
  for (int tries = 0; tries < 3; ++tries) {
    sigma_ = sigma_base_ * std::pow(1e2, tries);
    h_ = h_damped_;
    for (int i = 0; i < n_eq_; ++i) {
      h_.noalias() += sigma_ / std::max(1e-12, a_eq_.row(i).squaredNorm()) * a_eq_.row(i).transpose() * a_eq_.row(i);
    }
    for (const int i : rows) {
      h_.noalias() += sigma_ / std::max(1e-12, a_in_.row(i).squaredNorm()) * a_in_.row(i).transpose() * a_in_.row(i);
    }
    q_qp_ = SigmaLinear(rows, sigma_);
    if (Eigen::LLT<Eigen::MatrixXd>(h_).info() == Eigen::Success) return true;
  }
  return false;
}

// Back to h with the equalities' sigma term only.
void SqpIteration::UseEqModel() {
  h_ = h_eq_;
  q_qp_ = q_eq_;
  sigma_ = sigma_eq_;
}

// The last resort for an indefinite model: its eigenvalues clipped at a floor.
void SqpIteration::Clip(Eigen::MatrixXd* h) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(*h);
  HARRIER_SQP_TRACE("  clip: min eig %.3g max %.3g\n", eig.eigenvalues().minCoeff(), eig.eigenvalues().maxCoeff());
  const double floor = 1e-8 * std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff());
  *h = eig.eigenvectors() * eig.eigenvalues().cwiseMax(floor).asDiagonal() * eig.eigenvectors().transpose();
}

// The QP from the last active set (prepared: H and the rows factored ahead); again
// without the bounds' sigma term if the QP dropped one of them; elastic when infeasible.
// False when no QP could be solved.
bool SqpIteration::SolveQp(const PreparedDenseQp* prepared) {
  const std::vector<int> active_start = active_;
  qp_ = prepared != nullptr && prepared->ok()
            ? prepared->Solve(q_qp_, b_eq_, b_in_, &active_, context_.Deadline())
            : SolveDenseQp(h_, q_qp_, a_eq_, b_eq_, a_in_, b_in_, &active_, context_.Deadline());
  result_->inner_iterations += qp_.iterations;
  if (!augmented_.empty()) {
    // A bound the QP dropped was not in the null space the sigma term assumed, so this
    // model was not the Lagrangian's: solve again with the equalities' term, clipped.
    // (Measured against Gauss-Newton here, and against augmenting again with the bounds
    // kept: each moved the slow solves, neither removed them; docs/ntg.md, "Alternatives
    // considered".)
    bool kept = qp_.ok;
    for (const int i : augmented_) kept = kept && std::find(active_.begin(), active_.end(), i) != active_.end();
    if (!kept) {
      HARRIER_SQP_TRACE("  augmented bounds left the active set\n");
      augmented_.clear();
      UseEqModel();
      Clip(&h_);
      active_ = active_start;
      qp_ = SolveDenseQp(h_, q_qp_, a_eq_, b_eq_, a_in_, b_in_, &active_, context_.Deadline());
      result_->inner_iterations += qp_.iterations;
    }
  }
  elastic_penalty_ = 0.0;
  if (!qp_.ok && n_in_ > 0) {
    // Inconsistent linearisation (far from a solution): elastic inequality rows.
    // Its step is not limited by the constraints: damped harder (u >= 0.1), or far from
    // a solution it jumps to another basin.
    elastic_penalty_ = std::max(1e4, 10.0 * rho_regular_);
    h_.diagonal() += std::max(0.0, 0.1 - damping_) * scale_;
    qp_ = SolveElasticQp(h_, q_qp_, a_eq_, b_eq_, a_in_, b_in_, elastic_penalty_, &active_,
                         context_.Deadline());
    result_->inner_iterations += qp_.iterations;
  }
  if (!qp_.ok) return false;
  b_.sqp_active = active_;
  return true;
}

// Multipliers in the AL convention (grad J + G' lambda = 0). An elastic QP's are
// penalty-sized, no guide to the curvature: the next model is Gauss-Newton.
void SqpIteration::TakeMultipliers() {
  lambda_.setZero();
  if (elastic_penalty_ != 0.0) return;
  for (int i = 0; i < n_eq_; ++i) lambda_(b_.eq_rows[i]) -= qp_.u_eq(i);
  for (int i = 0; i < n_in_; ++i) {
    lambda_(b_.in_rows[i].first) -= b_.in_rows[i].second * qp_.u_in(i);
  }
}

// Feasible and a negligible step or predicted decrease. (A small step under heavy
// damping is no evidence of a stationary point.)
bool SqpIteration::Converged() const {
  const double pred_merit_now = pred_ + rho_ * now_.l1;
  return now_.max_viol <= options_.constraint_tolerance && damping_ <= 1.0 &&
         (qp_.x.lpNorm<Eigen::Infinity>() <=
              options_.sqp_step_tolerance * (1.0 + b_.v.lpNorm<Eigen::Infinity>()) ||
          pred_merit_now <= options_.sqp_function_tolerance * (1.0 + now_.cost));
}

// The l1 merit's penalty (above the QP multipliers) and its predicted decrease.
void SqpIteration::UpdatePenalties() {
  const double u_max = std::max(qp_.u_eq.size() ? qp_.u_eq.lpNorm<Eigen::Infinity>() : 0.0,
                                qp_.u_in.size() ? qp_.u_in.lpNorm<Eigen::Infinity>() : 0.0);
  if (elastic_penalty_ == 0.0) rho_regular_ = std::max(rho_regular_, 1.5 * u_max + 1e-6);
  rho_ = std::max({rho_, rho_regular_, elastic_penalty_});
  merit0_ = now_.cost + rho_ * now_.l1;
  // The QP step meets the linearised rows (up to the elastic slacks).
  pred_merit_ = pred_ + rho_ * (now_.l1 - qp_.slack_l1);
  UpdateAlPenalty();
}

// The second merit: the augmented Lagrangian J + psi(g) with the new multipliers (PHR
// form, penalty rho_al). Near a solution the tangential steps regenerate a violation
// of O(|d|^2), which the l1 merit charges at rho (its Maratos effect: ratios of
// 0.4-0.55 that freeze the damping); the AL merit charges it through lambda'g, which
// the second-order model (the Lagrangian curvature) predicts, so its ratio goes to 1.
// rho_al doubles until its predicted decrease is positive and >= rho_al sum c^2 / 4.
void SqpIteration::UpdateAlPenalty() {
  pred_al_ = -1.0;
  if (elastic_penalty_ == 0.0) {
    const Eigen::VectorXd g_lin = g_ + b_.jac.bottomRows(m_g_) * qp_.x;
    double c2 = 0.0;
    for (int k = 0; k < m_g_; ++k) {
      // |g - b| on an equality
      const double c = std::max({0.0, g_(k) - b_.upper(k), b_.lower(k) - g_(k)});
      c2 += c * c;
    }
    // rho_al only grows (at most 60 doublings an iteration); an iteration where no penalty
    // passes the test leaves it as it was and is judged on the l1 merit alone.
    double rho_try = std::max(rho_al_, 1e-6);
    for (int tries = 0; tries < 60; ++tries, rho_try *= 2.0) {
      const double p = pred_ + AugmentedLagrangianTerm(g_, lambda_, b_.lower, b_.upper, rho_try) -
                       AugmentedLagrangianTerm(g_lin, lambda_, b_.lower, b_.upper, rho_try);
      if (p > 0.0 && p >= 0.25 * rho_try * c2) {
        pred_al_ = p;
        rho_al_ = rho_try;
        break;
      }
    }
  }
  merit0_al_ = pred_al_ > 0.0
                   ? now_.cost + AugmentedLagrangianTerm(g_, lambda_, b_.lower, b_.upper, rho_al_)
                   : 0.0;
}

// The QP step d, else its second-order correction, else backtracking along d. True when
// one was accepted; *full_step: d or the correction (not a backtracked step).
bool SqpIteration::LineSearch(bool* full_step) {
  ratio_ = -1.0;
  *full_step = (pred_merit_ > 0.0 && TryStep(qp_.x, false)) || SecondOrderCorrection();
  return *full_step || Backtrack();
}

// Trial step: accepted when either merit falls by a fraction of its model's prediction;
// the larger ratio drives the damping. values_first: the Jacobian only once the step is
// accepted (for the trial points that are often rejected: the second-order correction's).
bool SqpIteration::TryStep(const Eigen::VectorXd& step, bool values_first) {
  const Eigen::VectorXd v_trial = b_.v + step;
  if (values_first ? !EvaluateValues(v_trial, &b_.res_trial)
                   : !Evaluate(v_trial, &b_.res_trial, &b_.jac_trial)) {
    return false;
  }
  const Point trial = Stats(b_.res_trial);
  ratio_ = (merit0_ - (trial.cost + rho_ * trial.l1)) / std::max(pred_merit_, 1e-300);
  if (pred_al_ > 0.0) {
    const double merit_al = trial.cost + AugmentedLagrangianTerm(b_.res_trial.tail(m_g_), lambda_,
                                                                 b_.lower, b_.upper, rho_al_);
    HARRIER_SQP_TRACE("  ratio l1 %.3g al %.3g\n", ratio_, (merit0_al_ - merit_al) / pred_al_);
    ratio_ = std::max(ratio_, (merit0_al_ - merit_al) / pred_al_);
  }
  if (!(ratio_ > 1e-4)) return false;
  return Accept(v_trial, trial, !values_first);
}

// Second-order correction after a rejected full step: the same QP with the constraints
// linearised through the values at v + d (counters the Maratos effect of the l1 merit).
bool SqpIteration::SecondOrderCorrection() {
  if (!(pred_merit_ > 0.0 && now_.l1 > 0.0 && b_.res_trial.allFinite())) return false;
  const Eigen::VectorXd g_soc = b_.res_trial.tail(m_g_) - b_.jac.bottomRows(m_g_) * qp_.x;
  FillRhs(g_soc);
  std::vector<int> active_soc = b_.sqp_active;
  // The sigma term's linear part follows the corrected right-hand side.
  const Eigen::VectorXd q_soc = SigmaLinear(augmented_, sigma_);
  const DenseQpResult soc = SolveDenseQp(h_, q_soc, a_eq_, b_eq_, a_in_, b_in_, &active_soc, context_.Deadline());
  result_->inner_iterations += soc.iterations;
  return soc.ok && TryStep(soc.x, true);
}

// Backtracking along d (Armijo on the merit). The linearised constraints fix the part
// of d that restores feasibility whatever the damping, so damping alone cannot
// shorten a step that the constraints' curvature spoils.
bool SqpIteration::Backtrack() {
  const Eigen::VectorXd& d = qp_.x;
  const double slope = q_.dot(d) - rho_ * (now_.l1 - qp_.slack_l1);  // merit directional derivative
  for (double alpha = 0.5; slope < 0.0 && alpha >= 1e-3; alpha *= 0.5) {
    const Eigen::VectorXd v_trial = b_.v + alpha * d;
    if (!EvaluateValues(v_trial, &b_.res_trial)) continue;
    const Point trial = Stats(b_.res_trial);
    if (!(trial.cost + rho_ * trial.l1 <= merit0_ + 1e-4 * alpha * slope)) continue;
    if (Accept(v_trial, trial, false)) return true;
  }
  return false;
}

// Moves the iterate to v_trial, whose values are in res_trial (and Jacobian in
// jac_trial when have_jacobian). False, and no move, if the Jacobian is not finite.
bool SqpIteration::Accept(const Eigen::VectorXd& v_trial, const Point& trial,
                                     bool have_jacobian) {
  if (!have_jacobian && !Evaluate(v_trial, &b_.res_trial, &b_.jac_trial)) return false;
  last_step_ = (v_trial - b_.v).lpNorm<Eigen::Infinity>();
  b_.v = v_trial;  // in place (a ceres::Problem holds this memory)
  b_.res.swap(b_.res_trial);
  b_.jac.swap(b_.jac_trial);
  now_ = trial;
  relinearise_ = true;
  return true;
}

// The damping after the line search. False when no step was accepted and it passed 1e8.
bool SqpIteration::UpdateDamping(bool accepted, bool full_step) {
  if (!accepted) {
    damping_ *= damping_growth_;
    damping_growth_ *= 2.0;
    return damping_ < 1e8;
  }
  if (full_step) {
    damping_ = DampingAfterAcceptedStep(damping_, ratio_);
    damping_growth_ = 2.0;
  } else {
    damping_ = std::min(std::max(damping_ * 8.0, 1e-3), 1e8);
  }
  return true;
}

}  // namespace harrier::ntg
