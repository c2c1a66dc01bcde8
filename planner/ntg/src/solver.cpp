#include "harrier/ntg/solver.hpp"

#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/tiny_solver.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>

#include "evaluator.hpp"
#include "sqp.hpp"

namespace harrier::ntg {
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

// The constraint part of the PHR augmented Lagrangian, sum_k psi_k(g_k), for rows
// lower <= g <= upper and multipliers lambda (grad J + G' lambda = 0: lambda > 0 pushes
// on the upper bound). An equality row gives lambda c + rho c^2 / 2, c = g - b; an
// inequality side (max(0, lambda_side + rho viol_side)^2 - lambda_side^2) / (2 rho). A row
// whose lower and upper bounds are the same infinity is refused by OcpProblem::Validate.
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

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Levenberg-Marquardt as ceres::TinySolver: the damping u scales diag(J'J), clamped (the
// Marquardt scaling), and follows the ratio of actual to predicted decrease of an
// accepted step.
Eigen::VectorXd MarquardtScale(const Eigen::MatrixXd& jtj) {
  return jtj.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
}
double DampingAfterAcceptedStep(double damping, double ratio) {
  const double t = 2.0 * std::min(ratio, 1.0) - 1.0;
  return std::max(damping * std::max(1.0 / 3.0, 1.0 - t * t * t), 1e-12);
}

}  // namespace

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

struct NtgSolver::Backend {
  Eigen::VectorXd v;
  // kTinySolver
  TinyFunction tiny_function{nullptr};
  ceres::TinySolver<TinyFunction> tiny;
  // kCeresProblem: one Problem alive across solves, parameters written in place.
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Options ceres_options;
  // kSqp: the constraint rows as QP rows (fixed per problem, so active sets carry over
  // between iterations and solves), and the active set of the last QP.
  Eigen::VectorXd lower, upper;
  std::vector<int> eq_rows;
  std::vector<std::pair<int, double>> in_rows;  // (row, +1: g >= lb, -1: g <= ub)
  std::vector<int> sqp_active;
  bool cold = true;  // no multipliers yet (construction or ResetMultipliers())
  // kSqp scratch.
  Eigen::VectorXd res, res_trial;
  Eigen::MatrixXd jac, jac_trial;
};

namespace {

void Finish(const NtgEvaluator& e, const Eigen::VectorXd& v,
            std::chrono::steady_clock::time_point start, NtgStatus status, std::string message,
            NtgResult* result) {
  result->status = status;
  result->message = std::move(message);
  result->horizon_s = e.Horizon(v.data());
  result->trajectory = e.Trajectory(v.data());
  result->solve_time_s = SecondsSince(start);
}

// Sets raw constraint rows for the SQP and restores the AL rows on every exit.
class RawConstraintsScope {
 public:
  explicit RawConstraintsScope(NtgEvaluator* e) : e_(e) { e_->raw_constraints = true; }
  ~RawConstraintsScope() { e_->raw_constraints = false; }
  RawConstraintsScope(const RawConstraintsScope&) = delete;
  RawConstraintsScope& operator=(const RawConstraintsScope&) = delete;

 private:
  NtgEvaluator* e_;
};

}  // namespace

// The SQP iterations of one SolveSqp() call: the state the iterations share, each step
// one function. The evaluator gives raw constraint rows while this lives.
class NtgSolver::SqpIteration {
 public:
  SqpIteration(NtgSolver* solver, std::chrono::steady_clock::time_point start, NtgResult* result);
  /// kConverged, kNumericalFailure (at the guess: nothing else in *result is set), or
  /// kTimeLimit / kMaxIterations with the reason in *failure. result->cost and
  /// max_violation are those of the last iterate.
  NtgStatus Run(std::string* failure);
  /// Real-time iteration, preparation: evaluates at the iterate and the evaluator's
  /// initial values, with the residuals' Jacobian in the initial values, and builds the
  /// QP. result->cost and max_violation are the iterate's. False on non-finite values.
  bool PrepareRealTime();
  /// Real-time iteration, feedback: the prepared QP with the initial values moved by dx
  /// folded in to first order, and the full step. False when the QP fails (no step).
  bool FeedbackRealTime(const Eigen::VectorXd& dx);

 private:
  struct Point {  // cost, max violation and l1 violation of a residual vector
    double cost = 0.0, max_viol = 0.0, l1 = 0.0;
  };
  Point Stats(const Eigen::VectorXd& res) const;
  bool Evaluate(const Eigen::VectorXd& v, Eigen::VectorXd* res, Eigen::MatrixXd* jac) const;
  bool EvaluateValues(const Eigen::VectorXd& v, Eigen::VectorXd* res) const;

  void Linearise();
  void FillRhs(const Eigen::VectorXd& g);
  void BuildQp();
  void Convexify();
  Eigen::VectorXd SigmaLinear(const std::vector<int>& rows, double sigma) const;
  bool Augment(const std::vector<int>& rows);
  void UseEqModel();
  static void Clip(Eigen::MatrixXd* h);
  bool SolveQp(const PreparedDenseQp* prepared = nullptr);
  void TakeMultipliers();
  bool Converged() const;
  void UpdatePenalties();
  void UpdateAlPenalty();
  bool LineSearch(bool* full_step);
  bool TryStep(const Eigen::VectorXd& step, bool values_first);
  bool SecondOrderCorrection();
  bool Backtrack();
  bool Accept(const Eigen::VectorXd& v_trial, const Point& trial, bool have_jacobian);
  bool UpdateDamping(bool accepted, bool full_step);

  const NtgOptions& options_;
  NtgEvaluator& e_;
  Backend& b_;
  const std::chrono::steady_clock::time_point start_;
  // When the solve's time budget ends (never without one): the QPs stop there too.
  std::chrono::steady_clock::time_point Deadline() const {
    if (!(options_.max_solve_time_s > 0.0)) return std::chrono::steady_clock::time_point::max();
    return start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(options_.max_solve_time_s));
  }
  NtgResult* result_;
  const RawConstraintsScope raw_;
  const int n_, m_r_, m_g_, n_eq_, n_in_;

  // Iterate and penalties.
  Point now_;
  double rho_ = 0.0;          // l1 merit penalty
  double rho_regular_ = 0.0;  // the part of rho from non-elastic QP multipliers
  double rho_al_ = 0.0;       // augmented-Lagrangian merit penalty
  double damping_;            // LM parameter u: H = J'J + u D
  double damping_growth_ = 2.0;
  double last_step_ = kInf;   // |accepted step|_inf
  // Linearisation at the iterate (rebuilt after an accepted step).
  bool relinearise_ = true;
  bool use_curvature_ = false;
  Eigen::MatrixXd jtj_, h_model_, curvature_, a_eq_, a_in_;
  Eigen::VectorXd q_, scale_, g_;
  // This iteration's QP: min 1/2 d'h d + q_qp'd s.t. a_eq d = b_eq, a_in d >= b_in.
  Eigen::MatrixXd h_;
  Eigen::VectorXd q_qp_, b_eq_, b_in_;
  std::vector<int> active_;    // warm start in, the QP's active set out
  double sigma_ = 0.0;         // weight of the sigma term in h_ and q_qp_
  double sigma_base_ = 0.0;    // Augment()'s first sigma
  std::vector<int> augmented_;  // the bound rows in the sigma term (active in the last QP)
  Eigen::MatrixXd h_damped_;    // h before any sigma term
  Eigen::MatrixXd h_eq_;        // h with the equalities' sigma term only
  Eigen::VectorXd q_eq_;
  double sigma_eq_ = 0.0;
  DenseQpResult qp_;
  double elastic_penalty_ = 0.0;  // > 0: qp_ is the elastic QP's
  // Predicted decreases and merits at the iterate.
  double pred_ = 0.0;        // of J
  double merit0_ = 0.0;      // l1 merit
  double pred_merit_ = 0.0;
  double pred_al_ = -1.0;    // of the AL merit; <= 0: not used this iteration
  double merit0_al_ = 0.0;
  double ratio_ = -1.0;      // actual / predicted decrease of the last trial step
  // Real-time iteration: d r / d x0 and what the feedback needs of it.
  Eigen::MatrixXd jx_, qx_, gx_;  // all rows; J_r' J_x0,r; the constraint rows'
  Eigen::VectorXd q0_;            // J_r' r at the prepared point
  PreparedDenseQp rti_qp_;        // the QP's H and rows, factored in the preparation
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
  evaluator_->mu = options_.initial_penalty;
  backend_ = std::make_unique<Backend>();
  backend_->v = Eigen::VectorXd::Zero(evaluator_->NumVariables());
  if (evaluator_->problem().free_final_time) {
    backend_->v(evaluator_->NumVariables() - 1) = std::log(evaluator_->problem().horizon_s);
  }
  backend_->tiny_function.evaluator = evaluator_.get();
  {
    Backend& b = *backend_;
    evaluator_->ConstraintBounds(&b.lower, &b.upper);
    for (int k = 0; k < b.lower.size(); ++k) {
      if (b.lower(k) == b.upper(k)) {
        b.eq_rows.push_back(k);
        continue;
      }
      if (std::isfinite(b.lower(k))) b.in_rows.emplace_back(k, 1.0);
      if (std::isfinite(b.upper(k))) b.in_rows.emplace_back(k, -1.0);
    }
    const int m = evaluator_->NumResiduals();
    const int n = evaluator_->NumVariables();
    b.res.resize(m);
    b.res_trial.resize(m);
    b.jac.resize(m, n);
    b.jac_trial.resize(m, n);
  }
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

bool NtgSolver::Measure(double* cost, double* max_violation) const {
  Eigen::VectorXd lambda_new;
  return evaluator_->Stats(backend_->v.data(), cost, max_violation, &lambda_new);
}
const ceres::CostFunction& NtgSolver::cost_function() const { return *evaluator_; }
const Eigen::VectorXd& NtgSolver::variables() const { return backend_->v; }
model::SplineTrajectory NtgSolver::CurrentTrajectory() const {
  return evaluator_->Trajectory(backend_->v.data());
}

bool NtgSolver::SetInitialValues(int output, const std::vector<double>& values) {
  rti_.reset();
  return evaluator_->SetInitialValues(output, values);
}
bool NtgSolver::SetFinalValues(int output, const std::vector<double>& values) {
  rti_.reset();
  return evaluator_->SetFinalValues(output, values);
}

bool NtgSolver::SetHorizon(double horizon_s) {
  rti_.reset();
  if (!std::isfinite(horizon_s) || !(horizon_s > 0.0)) return false;
  if (evaluator_->problem().free_final_time) {
    backend_->v(evaluator_->NumVariables() - 1) = std::log(horizon_s);
  } else {
    evaluator_->SetFixedHorizon(horizon_s);
  }
  return true;
}

bool NtgSolver::SetGuess(const std::vector<Eigen::VectorXd>& coefficients) {
  rti_.reset();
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
  rti_.reset();
  const model::SplineTrajectory old = CurrentTrajectory();
  std::vector<Eigen::VectorXd> c(old.outputs.size());
  for (size_t j = 0; j < c.size(); ++j) {
    c[j] = evaluator_->RefitShifted(static_cast<int>(j), old, dt_s, old.horizon_s);
  }
  evaluator_->SetVariablesFromCoefficients(c, old.horizon_s, backend_->v.data());
}

NtgSolver::Snapshot NtgSolver::Save() const {
  return Snapshot{backend_->v, evaluator_->lambda, evaluator_->mu, backend_->sqp_active,
                  backend_->cold};
}

void NtgSolver::Restore(const Snapshot& s) {
  rti_.reset();
  if (s.v.size() != backend_->v.size() || s.lambda.size() != evaluator_->lambda.size()) return;
  backend_->v = s.v;  // same size: in place (a ceres::Problem holds this memory)
  evaluator_->lambda = s.lambda;
  evaluator_->mu = s.mu;
  backend_->sqp_active = s.sqp_active;
  backend_->cold = s.cold;
}

void NtgSolver::ResetMultipliers() {
  rti_.reset();
  backend_->sqp_active.clear();
  backend_->cold = true;
  evaluator_->lambda.setZero();
  evaluator_->mu = options_.initial_penalty;
}

NtgResult NtgSolver::Solve(double max_solve_time_s) {
  const double configured = options_.max_solve_time_s;
  options_.max_solve_time_s = std::isfinite(max_solve_time_s) ? std::max(0.0, max_solve_time_s) : 0.0;
  NtgResult result = Solve();
  options_.max_solve_time_s = configured;
  return result;
}

NtgResult NtgSolver::Solve() {
  const auto start = std::chrono::steady_clock::now();
  rti_.reset();
  try {
    if (!backend_->v.allFinite()) {
      NtgResult result;
      Finish(*evaluator_, backend_->v, start, NtgStatus::kInvalidInput, "non-finite initial guess",
             &result);
      return result;
    }
    return options_.backend == NtgBackend::kSqp ? SolveSqp(start)
                                                 : SolveAl(start, options_.constraint_tolerance);
  } catch (const std::exception& ex) {  // e.g. std::bad_alloc: reported, never thrown
    evaluator_->raw_constraints = false;
    NtgResult result;
    result.status = NtgStatus::kNumericalFailure;
    result.message = std::string("exception: ") + ex.what();
    result.horizon_s = evaluator_->Horizon(backend_->v.data());
    result.trajectory = evaluator_->Trajectory(backend_->v.data());
    return result;
  }
}

NtgSolver::SqpIteration::SqpIteration(NtgSolver* solver,
                                      std::chrono::steady_clock::time_point start,
                                      NtgResult* result)
    : options_(solver->options_),
      e_(*solver->evaluator_),
      b_(*solver->backend_),
      start_(start),
      result_(result),
      raw_(&e_),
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

NtgStatus NtgSolver::SqpIteration::Run(std::string* failure) {
  if (!Evaluate(b_.v, &b_.res, &b_.jac)) {
    *failure = "non-finite residuals at the guess";
    return NtgStatus::kNumericalFailure;
  }
  now_ = Stats(b_.res);
  NtgStatus status = NtgStatus::kMaxIterations;
  *failure = "SQP iterations exhausted";
  const double budget_s = options_.max_solve_time_s;
  for (int it = 1; it <= options_.sqp_max_iterations; ++it) {
    if (budget_s > 0.0 && SecondsSince(start_) >= budget_s) {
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
      HARRIER_SQP_TRACE("CONVERGED %d its %.0f us\n", it, 1e6 * SecondsSince(start_));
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

bool NtgSolver::SqpIteration::PrepareRealTime() {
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

bool NtgSolver::SqpIteration::FeedbackRealTime(const Eigen::VectorXd& dx) {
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

NtgSolver::SqpIteration::Point NtgSolver::SqpIteration::Stats(const Eigen::VectorXd& res) const {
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

bool NtgSolver::SqpIteration::Evaluate(const Eigen::VectorXd& v, Eigen::VectorXd* res,
                                       Eigen::MatrixXd* jac) const {
  return e_.EvaluateColMajor(v.data(), res->data(), jac->data()) && res->allFinite() &&
         jac->allFinite();
}

bool NtgSolver::SqpIteration::EvaluateValues(const Eigen::VectorXd& v, Eigen::VectorXd* res) const {
  return e_.EvaluateColMajor(v.data(), res->data(), nullptr) && res->allFinite();
}

// J'J, J'r and the QP's constraint rows at the iterate, and the model h_model.
void NtgSolver::SqpIteration::Linearise() {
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
      e_.lambda.lpNorm<Eigen::Infinity>() <= 1e2 * (1.0 + q_.lpNorm<Eigen::Infinity>()) &&
      (reuse || e_.LagrangianCurvature(b_.v.data(), e_.lambda, &curvature_));
  if (use_curvature_) h_model_ += curvature_;
}

// QP right-hand sides for constraint values g (g = g(v), or g(v + d) - G d for the
// second-order correction).
void NtgSolver::SqpIteration::FillRhs(const Eigen::VectorXd& g) {
  for (int i = 0; i < n_eq_; ++i) b_eq_(i) = b_.lower(b_.eq_rows[i]) - g(b_.eq_rows[i]);
  for (int i = 0; i < n_in_; ++i) {
    const auto [row, sign] = b_.in_rows[i];
    b_in_(i) = sign > 0 ? b_.lower(row) - g(row) : g(row) - b_.upper(row);
  }
}

// The damped model, the right-hand sides and the warm start; then positive definite.
void NtgSolver::SqpIteration::BuildQp() {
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
void NtgSolver::SqpIteration::Convexify() {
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
Eigen::VectorXd NtgSolver::SqpIteration::SigmaLinear(const std::vector<int>& rows, double sigma) const {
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
bool NtgSolver::SqpIteration::Augment(const std::vector<int>& rows) {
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
void NtgSolver::SqpIteration::UseEqModel() {
  h_ = h_eq_;
  q_qp_ = q_eq_;
  sigma_ = sigma_eq_;
}

// The last resort for an indefinite model: its eigenvalues clipped at a floor.
void NtgSolver::SqpIteration::Clip(Eigen::MatrixXd* h) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(*h);
  HARRIER_SQP_TRACE("  clip: min eig %.3g max %.3g\n", eig.eigenvalues().minCoeff(), eig.eigenvalues().maxCoeff());
  const double floor = 1e-8 * std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff());
  *h = eig.eigenvectors() * eig.eigenvalues().cwiseMax(floor).asDiagonal() * eig.eigenvectors().transpose();
}

// The QP from the last active set (prepared: H and the rows factored ahead); again
// without the bounds' sigma term if the QP dropped one of them; elastic when infeasible.
// False when no QP could be solved.
bool NtgSolver::SqpIteration::SolveQp(const PreparedDenseQp* prepared) {
  const std::vector<int> active_start = active_;
  qp_ = prepared != nullptr && prepared->ok()
            ? prepared->Solve(q_qp_, b_eq_, b_in_, &active_, Deadline())
            : SolveDenseQp(h_, q_qp_, a_eq_, b_eq_, a_in_, b_in_, &active_, Deadline());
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
      qp_ = SolveDenseQp(h_, q_qp_, a_eq_, b_eq_, a_in_, b_in_, &active_, Deadline());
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
                         Deadline());
    result_->inner_iterations += qp_.iterations;
  }
  if (!qp_.ok) return false;
  b_.sqp_active = active_;
  return true;
}

// Multipliers in the AL convention (grad J + G' lambda = 0). An elastic QP's are
// penalty-sized, no guide to the curvature: the next model is Gauss-Newton.
void NtgSolver::SqpIteration::TakeMultipliers() {
  e_.lambda.setZero();
  if (elastic_penalty_ != 0.0) return;
  for (int i = 0; i < n_eq_; ++i) e_.lambda(b_.eq_rows[i]) -= qp_.u_eq(i);
  for (int i = 0; i < n_in_; ++i) {
    e_.lambda(b_.in_rows[i].first) -= b_.in_rows[i].second * qp_.u_in(i);
  }
}

// Feasible and a negligible step or predicted decrease. (A small step under heavy
// damping is no evidence of a stationary point.)
bool NtgSolver::SqpIteration::Converged() const {
  const double pred_merit_now = pred_ + rho_ * now_.l1;
  return now_.max_viol <= options_.constraint_tolerance && damping_ <= 1.0 &&
         (qp_.x.lpNorm<Eigen::Infinity>() <=
              options_.sqp_step_tolerance * (1.0 + b_.v.lpNorm<Eigen::Infinity>()) ||
          pred_merit_now <= options_.sqp_function_tolerance * (1.0 + now_.cost));
}

// The l1 merit's penalty (above the QP multipliers) and its predicted decrease.
void NtgSolver::SqpIteration::UpdatePenalties() {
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
void NtgSolver::SqpIteration::UpdateAlPenalty() {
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
      const double p = pred_ + AugmentedLagrangianTerm(g_, e_.lambda, b_.lower, b_.upper, rho_try) -
                       AugmentedLagrangianTerm(g_lin, e_.lambda, b_.lower, b_.upper, rho_try);
      if (p > 0.0 && p >= 0.25 * rho_try * c2) {
        pred_al_ = p;
        rho_al_ = rho_try;
        break;
      }
    }
  }
  merit0_al_ = pred_al_ > 0.0
                   ? now_.cost + AugmentedLagrangianTerm(g_, e_.lambda, b_.lower, b_.upper, rho_al_)
                   : 0.0;
}

// The QP step d, else its second-order correction, else backtracking along d. True when
// one was accepted; *full_step: d or the correction (not a backtracked step).
bool NtgSolver::SqpIteration::LineSearch(bool* full_step) {
  ratio_ = -1.0;
  *full_step = (pred_merit_ > 0.0 && TryStep(qp_.x, false)) || SecondOrderCorrection();
  return *full_step || Backtrack();
}

// Trial step: accepted when either merit falls by a fraction of its model's prediction;
// the larger ratio drives the damping. values_first: the Jacobian only once the step is
// accepted (for the trial points that are often rejected: the second-order correction's).
bool NtgSolver::SqpIteration::TryStep(const Eigen::VectorXd& step, bool values_first) {
  const Eigen::VectorXd v_trial = b_.v + step;
  if (values_first ? !EvaluateValues(v_trial, &b_.res_trial)
                   : !Evaluate(v_trial, &b_.res_trial, &b_.jac_trial)) {
    return false;
  }
  const Point trial = Stats(b_.res_trial);
  ratio_ = (merit0_ - (trial.cost + rho_ * trial.l1)) / std::max(pred_merit_, 1e-300);
  if (pred_al_ > 0.0) {
    const double merit_al = trial.cost + AugmentedLagrangianTerm(b_.res_trial.tail(m_g_), e_.lambda,
                                                                 b_.lower, b_.upper, rho_al_);
    HARRIER_SQP_TRACE("  ratio l1 %.3g al %.3g\n", ratio_, (merit0_al_ - merit_al) / pred_al_);
    ratio_ = std::max(ratio_, (merit0_al_ - merit_al) / pred_al_);
  }
  if (!(ratio_ > 1e-4)) return false;
  return Accept(v_trial, trial, !values_first);
}

// Second-order correction after a rejected full step: the same QP with the constraints
// linearised through the values at v + d (counters the Maratos effect of the l1 merit).
bool NtgSolver::SqpIteration::SecondOrderCorrection() {
  if (!(pred_merit_ > 0.0 && now_.l1 > 0.0 && b_.res_trial.allFinite())) return false;
  const Eigen::VectorXd g_soc = b_.res_trial.tail(m_g_) - b_.jac.bottomRows(m_g_) * qp_.x;
  FillRhs(g_soc);
  std::vector<int> active_soc = b_.sqp_active;
  // The sigma term's linear part follows the corrected right-hand side.
  const Eigen::VectorXd q_soc = SigmaLinear(augmented_, sigma_);
  const DenseQpResult soc = SolveDenseQp(h_, q_soc, a_eq_, b_eq_, a_in_, b_in_, &active_soc, Deadline());
  result_->inner_iterations += soc.iterations;
  return soc.ok && TryStep(soc.x, true);
}

// Backtracking along d (Armijo on the merit). The linearised constraints fix the part
// of d that restores feasibility whatever the damping, so damping alone cannot
// shorten a step that the constraints' curvature spoils.
bool NtgSolver::SqpIteration::Backtrack() {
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
bool NtgSolver::SqpIteration::Accept(const Eigen::VectorXd& v_trial, const Point& trial,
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
bool NtgSolver::SqpIteration::UpdateDamping(bool accepted, bool full_step) {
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

NtgSolver::RealTimePreparation NtgSolver::PrepareRealTimeIteration() {
  const auto start = std::chrono::steady_clock::now();
  rti_.reset();
  RealTimePreparation out;
  auto fail = [&](NtgStatus status, std::string message) {
    rti_.reset();
    evaluator_->raw_constraints = false;
    out.status = status;
    out.message = std::move(message);
    out.time_s = SecondsSince(start);
    return out;
  };
  try {
    if (evaluator_->problem().free_final_time) {
      return fail(NtgStatus::kInvalidInput, "real-time iterations need a fixed final time");
    }
    if (!backend_->v.allFinite()) return fail(NtgStatus::kInvalidInput, "non-finite variables");
    rti_result_ = NtgResult{};
    rti_initial_values_ = evaluator_->InitialValues();
    rti_ = std::make_unique<SqpIteration>(this, start, &rti_result_);
    if (!rti_->PrepareRealTime()) return fail(NtgStatus::kNumericalFailure, "non-finite residuals at the prepared point");
    backend_->cold = false;
  } catch (const std::exception& ex) {
    return fail(NtgStatus::kNumericalFailure, std::string("exception: ") + ex.what());
  }
  evaluator_->raw_constraints = false;  // the feedback evaluates nothing
  out.status = NtgStatus::kConverged;
  out.cost = rti_result_.cost;
  out.max_violation = rti_result_.max_violation;
  out.time_s = SecondsSince(start);
  return out;
}

NtgResult NtgSolver::FeedbackRealTimeIteration(const std::vector<std::vector<double>>& initial_values) {
  const auto start = std::chrono::steady_clock::now();
  NtgResult result;
  auto finish = [&](NtgStatus status, std::string message) {
    rti_.reset();
    evaluator_->raw_constraints = false;
    Finish(*evaluator_, backend_->v, start, status, std::move(message), &result);
    return result;
  };
  try {
    if (!rti_) return finish(NtgStatus::kInvalidInput, "no prepared real-time iteration");
    const int outputs = static_cast<int>(evaluator_->problem().outputs.size());
    if (static_cast<int>(initial_values.size()) != outputs) {
      return finish(NtgStatus::kInvalidInput, "initial values: one entry per output required");
    }
    for (int j = 0; j < outputs; ++j) {
      if (!evaluator_->SetInitialValues(j, initial_values[j])) {
        return finish(NtgStatus::kInvalidInput, "initial values of output " + std::to_string(j) + " rejected");
      }
    }
    const Eigen::VectorXd dx = evaluator_->InitialValues() - rti_initial_values_;
    const bool ok = rti_->FeedbackRealTime(dx);
    result.cost = rti_result_.cost;
    result.max_violation = rti_result_.max_violation;
    result.outer_iterations = 1;
    result.inner_iterations = rti_result_.inner_iterations;
    if (!ok) return finish(NtgStatus::kNumericalFailure, "real-time iteration: QP infeasible or singular");
    return finish(NtgStatus::kConverged, "");
  } catch (const std::exception& ex) {
    return finish(NtgStatus::kNumericalFailure, std::string("exception: ") + ex.what());
  }
}

// No constraint rows: J = 1/2 |r|^2 alone, solved by Levenberg-Marquardt on the
// Gauss-Newton model (the damping and its update as ceres::TinySolver's) with the SQP's
// stopping rules. No AL prefix (there is nothing to penalise) and no Lagrangian curvature:
// the residuals' second-order part would cost one Jacobian per nonlinear flat entry and
// point, several times an iteration's work, where Gauss-Newton already converges fast.
NtgResult NtgSolver::SolveLeastSquares(std::chrono::steady_clock::time_point start) {
  Backend& b = *backend_;
  NtgEvaluator& e = *evaluator_;
  NtgResult result;
  auto finish = [&](NtgStatus status, std::string message) {
    Finish(e, b.v, start, status, std::move(message), &result);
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
  double damping = options_.sqp_damping;
  double growth = 2.0;
  bool relinearise = true;
  const double budget_s = options_.max_solve_time_s;
  for (int it = 1; it <= options_.sqp_max_iterations; ++it) {
    if (budget_s > 0.0 && SecondsSince(start) >= budget_s) {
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
    if (g.lpNorm<Eigen::Infinity>() <= options_.gradient_tolerance) return finish(NtgStatus::kConverged, "");
    h = jtj;
    h.diagonal() += damping * MarquardtScale(jtj);
    llt.compute(h);
    if (llt.info() != Eigen::Success) return finish(NtgStatus::kNumericalFailure, "singular Gauss-Newton model");
    d = -llt.solve(g);
    const double pred = -(g.dot(d) + 0.5 * d.dot(jtj * d));  // predicted decrease of J
    if (damping <= 1.0 && (d.lpNorm<Eigen::Infinity>() <= options_.sqp_step_tolerance * (1.0 + b.v.lpNorm<Eigen::Infinity>()) ||
                           pred <= options_.sqp_function_tolerance * (1.0 + cost))) {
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

NtgResult NtgSolver::SolveSqp(std::chrono::steady_clock::time_point start) {
  if (evaluator_->NumConstraintRows() == 0) return SolveLeastSquares(start);
  if (!options_.keep_multipliers) ResetMultipliers();
  NtgResult al;  // the cold start's, for its iteration counts
  if (backend_->cold && options_.sqp_cold_start_al_tolerance > 0.0) {
    // Cold start: a loose augmented Lagrangian solve first. Its penalty path finds the
    // basin the AL back end finds (from a poor guess the SQP can converge to another,
    // worse local minimum), and its multipliers seed the second-order model.
    al = SolveAl(start,
                 std::max(options_.constraint_tolerance, options_.sqp_cold_start_al_tolerance));
    // Out of time already: the next Solve() is a cold start again, from this iterate.
    if (al.status == NtgStatus::kTimeLimit) return al;
    if (al.status == NtgStatus::kNumericalFailure) ResetMultipliers();
  }
  backend_->cold = false;
  NtgResult result;
  std::string failure;
  const NtgStatus status = SqpIteration(this, start, &result).Run(&failure);
  if (status == NtgStatus::kNumericalFailure) {  // at the guess
    Finish(*evaluator_, backend_->v, start, status, failure, &result);
    return result;
  }
  result.outer_iterations += al.outer_iterations;
  result.inner_iterations += al.inner_iterations;
  if (status == NtgStatus::kConverged) {
    Finish(*evaluator_, backend_->v, start, status, "", &result);
    return result;
  }
  if (status == NtgStatus::kTimeLimit || !options_.sqp_fallback) {
    Finish(*evaluator_, backend_->v, start, status,
           failure + ": max violation " + std::to_string(result.max_violation), &result);
    return result;
  }
  // Fallback: the augmented Lagrangian from the SQP's last iterate, with the multipliers
  // and penalty reset (the QP multipliers of a failed SQP are no guide).
  ResetMultipliers();
  NtgResult fallback = SolveAl(start, options_.constraint_tolerance);
  fallback.outer_iterations += result.outer_iterations;
  fallback.inner_iterations += result.inner_iterations;
  fallback.message = "sqp: " + failure + "; augmented Lagrangian fallback" +
                     (fallback.message.empty() ? "" : ": " + fallback.message);
  return fallback;
}

NtgResult NtgSolver::SolveAl(std::chrono::steady_clock::time_point start,
                             double constraint_tolerance) {
  NtgResult result;
  Backend& b = *backend_;
  NtgEvaluator& e = *evaluator_;
  auto finish = [&](NtgStatus status, std::string message) {
    Finish(e, b.v, start, status, std::move(message), &result);
    return result;
  };
  if (!options_.keep_multipliers) ResetMultipliers();
  // Multipliers carry over; the penalty restarts (a large mu from the last solve would make
  // the warm inner problem ill-conditioned).
  if (options_.reset_penalty) e.mu = options_.initial_penalty;

  Eigen::VectorXd lambda_new;
  double prev_violation = kInf;
  Eigen::VectorXd best_v = b.v;
  double best_violation = kInf;
  const double budget_s = options_.max_solve_time_s;
  double inner_s = 0.0;  // time in inner solves, for their measured cost per iteration
  auto time_limit = [&]() {
    return finish(NtgStatus::kTimeLimit, "time limit of " + std::to_string(budget_s) +
                                             " s: max violation " + std::to_string(result.max_violation));
  };
  for (int outer = 1; outer <= options_.max_outer_iterations; ++outer) {
    const double remaining_s = budget_s - SecondsSince(start);
    if (budget_s > 0.0 && remaining_s <= 0.0) return time_limit();
    result.outer_iterations = outer;
    bool inner_converged = true;
    const auto inner_start = std::chrono::steady_clock::now();
    if (options_.backend != NtgBackend::kCeresProblem) {
      Eigen::VectorXd r(e.NumResiduals());
      if (!e.EvaluateColMajor(b.v.data(), r.data(), nullptr) || !r.allFinite()) {
        return finish(NtgStatus::kNumericalFailure, "non-finite residuals at the start of an inner solve");
      }
      auto& o = b.tiny.options;
      o.max_num_iterations = options_.max_inner_iterations;
      if (budget_s > 0.0) {
        // TinySolver cannot be interrupted: give it the iterations the budget still buys,
        // at the rate measured so far (before any: twice one Jacobian evaluation).
        double per_iteration_s = 0.0;
        if (result.inner_iterations > 0) {
          per_iteration_s = inner_s / result.inner_iterations;
        } else {
          const auto t = std::chrono::steady_clock::now();
          Eigen::MatrixXd jac(e.NumResiduals(), e.NumVariables());
          e.EvaluateColMajor(b.v.data(), r.data(), jac.data());
          per_iteration_s = 2.0 * SecondsSince(t);
        }
        const double affordable = remaining_s / std::max(per_iteration_s, 1e-9);
        if (affordable < 1.0) return time_limit();
        o.max_num_iterations = static_cast<int>(std::min<double>(o.max_num_iterations, affordable));
      }
      o.gradient_tolerance = options_.gradient_tolerance;
      o.parameter_tolerance = options_.parameter_tolerance;
      o.function_tolerance = options_.function_tolerance * (1.0 + 0.5 * r.squaredNorm());
      const auto& summary = b.tiny.Solve(b.tiny_function, &b.v);
      result.inner_iterations += summary.iterations;
      inner_converged = summary.status != ceres::TinySolver<TinyFunction>::HIT_MAX_ITERATIONS;
    } else {
      ceres::Solver::Summary summary;
      b.ceres_options.max_solver_time_in_seconds = budget_s > 0.0 ? remaining_s : 1e9;
      ceres::Solve(b.ceres_options, b.problem.get(), &summary);
      result.inner_iterations += static_cast<int>(summary.iterations.size());
      if (!summary.IsSolutionUsable()) {
        return finish(NtgStatus::kNumericalFailure, "ceres: " + summary.message);
      }
      inner_converged = summary.termination_type == ceres::CONVERGENCE;
    }
    inner_s += SecondsSince(inner_start);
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
    e.lambda = lambda_new;
    if (violation <= constraint_tolerance && inner_converged) {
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

}  // namespace harrier::ntg
