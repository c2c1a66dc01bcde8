#include "real_time.hpp"

#include <exception>
#include <string>
#include <utility>

#include "evaluator.hpp"
#include "solve_context.hpp"
#include "sqp_iteration.hpp"

namespace harrier::ntg {

RealTimeIteration::RealTimeIteration(const NtgOptions& options, NtgEvaluator* evaluator,
                                     SolverState* state, Eigen::VectorXd* multipliers)
    : options_(options), evaluator_(*evaluator), state_(*state), multipliers_(*multipliers) {}

RealTimeIteration::~RealTimeIteration() = default;

void RealTimeIteration::Discard() { prepared_.reset(); }

NtgSolver::RealTimePreparation RealTimeIteration::Prepare() {
  const SolveContext context{std::chrono::steady_clock::now(), options_.max_solve_time_s};
  prepared_.reset();
  NtgSolver::RealTimePreparation out;
  auto fail = [&](NtgStatus status, std::string message) {
    prepared_.reset();
    out.status = status;
    out.message = std::move(message);
    out.time_s = SecondsSince(context.start);
    return out;
  };
  try {
    if (evaluator_.problem().free_final_time) {
      return fail(NtgStatus::kInvalidInput, "real-time iterations need a fixed final time");
    }
    if (!state_.v.allFinite()) return fail(NtgStatus::kInvalidInput, "non-finite variables");
    result_ = NtgResult{};
    initial_values_ = evaluator_.InitialValues();
    prepared_ = std::make_unique<SqpIteration>(options_, context, evaluator_, &state_, &multipliers_, &result_);
    if (!prepared_->PrepareRealTime()) return fail(NtgStatus::kNumericalFailure, "non-finite residuals at the prepared point");
    state_.cold = false;
  } catch (const std::exception& ex) {
    return fail(NtgStatus::kNumericalFailure, std::string("exception: ") + ex.what());
  }
  out.status = NtgStatus::kConverged;
  out.cost = result_.cost;
  out.max_violation = result_.max_violation;
  out.time_s = SecondsSince(context.start);
  return out;
}

NtgResult RealTimeIteration::Feedback(const std::vector<std::vector<double>>& initial_values) {
  const SolveContext context{std::chrono::steady_clock::now(), options_.max_solve_time_s};
  NtgResult result;
  auto finish = [&](NtgStatus status, std::string message) {
    prepared_.reset();
    context.Finish(evaluator_, state_.v, status, std::move(message), &result);
    return result;
  };
  try {
    if (!prepared_) return finish(NtgStatus::kInvalidInput, "no prepared real-time iteration");
    const int outputs = static_cast<int>(evaluator_.problem().outputs.size());
    if (static_cast<int>(initial_values.size()) != outputs) {
      return finish(NtgStatus::kInvalidInput, "initial values: one entry per output required");
    }
    for (int j = 0; j < outputs; ++j) {
      if (!evaluator_.SetInitialValues(j, initial_values[j])) {
        return finish(NtgStatus::kInvalidInput, "initial values of output " + std::to_string(j) + " rejected");
      }
    }
    const Eigen::VectorXd dx = evaluator_.InitialValues() - initial_values_;
    const bool ok = prepared_->FeedbackRealTime(dx);
    result.cost = result_.cost;
    result.max_violation = result_.max_violation;
    result.outer_iterations = 1;
    result.inner_iterations = result_.inner_iterations;
    if (!ok) return finish(NtgStatus::kNumericalFailure, "real-time iteration: QP infeasible or singular");
    return finish(NtgStatus::kConverged, "");
  } catch (const std::exception& ex) {
    return finish(NtgStatus::kNumericalFailure, std::string("exception: ") + ex.what());
  }
}

// The two phases of one SQP iteration: Linearise() and BuildQp() ahead of the estimate,
// the QP's right-hand sides and its solve once it is there.
bool SqpIteration::PrepareRealTime() {
  jx_.resize(m_r_ + m_g_, e_.NumInitialValues());
  if (!e_.EvaluateColMajor(b_.v.data(), b_.res.data(), b_.jac.data(), jx_.data()) ||
      !b_.res.allFinite() || !b_.jac.allFinite() || !jx_.allFinite()) {
    return false;
  }
  now_ = Stats(b_.res);
  result_->cost = now_.cost;
  result_->max_violation = now_.max_viol;
  result_->outer_iterations = 1;
  Linearise();
  BuildQp();
  rti_qp_.Prepare(h_, a_eq_, a_in_, &b_.sqp_active);
  q0_ = q_;
  qx_.noalias() = b_.jac.topRows(m_r_).transpose() * jx_.topRows(m_r_);
  gx_ = jx_.bottomRows(m_g_);
  return true;
}

bool SqpIteration::FeedbackRealTime(const Eigen::VectorXd& dx) {
  // To first order the residuals move by J_x0 dx: the gradient and the rows' right-hand
  // sides follow; the Hessian (and its convexification) stay.
  q_.noalias() = q0_ + qx_ * dx;
  FillRhs(g_ + gx_ * dx);
  q_eq_ = SigmaLinear({}, sigma_eq_);
  q_qp_ = SigmaLinear(augmented_, sigma_);
  active_ = b_.sqp_active;
  if (!SolveQp(&rti_qp_)) return false;
  TakeMultipliers();
  b_.v += qp_.x;  // in place (a ceres::Problem holds this memory)
  return true;
}


}  // namespace harrier::ntg
