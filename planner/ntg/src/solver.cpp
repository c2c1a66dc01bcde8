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

// Developer trace of the SQP iterations: build with -DHARRIER_SQP_TRACE_ON.
#ifdef HARRIER_SQP_TRACE_ON
#define HARRIER_SQP_TRACE(...) std::fprintf(stderr, __VA_ARGS__)
#else
#define HARRIER_SQP_TRACE(...) ((void)0)
#endif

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
const ceres::CostFunction& NtgSolver::cost_function() const { return *evaluator_; }
const Eigen::VectorXd& NtgSolver::variables() const { return backend_->v; }
model::SplineTrajectory NtgSolver::CurrentTrajectory() const {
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
  if (s.v.size() != backend_->v.size() || s.lambda.size() != evaluator_->lambda.size()) return;
  backend_->v = s.v;  // same size: in place (a ceres::Problem holds this memory)
  evaluator_->lambda = s.lambda;
  evaluator_->mu = s.mu;
  backend_->sqp_active = s.sqp_active;
  backend_->cold = s.cold;
}

void NtgSolver::ResetMultipliers() {
  backend_->sqp_active.clear();
  backend_->cold = true;
  evaluator_->lambda.setZero();
  evaluator_->mu = options_.initial_penalty;
}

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

NtgResult NtgSolver::Solve(double max_solve_time_s) {
  const double configured = options_.max_solve_time_s;
  options_.max_solve_time_s = std::isfinite(max_solve_time_s) ? std::max(0.0, max_solve_time_s) : 0.0;
  NtgResult result = Solve();
  options_.max_solve_time_s = configured;
  return result;
}

NtgResult NtgSolver::Solve() {
  const auto start = std::chrono::steady_clock::now();
  try {
    if (!backend_->v.allFinite()) {
      NtgResult result;
      Finish(*evaluator_, backend_->v, start, NtgStatus::kInvalidInput, "non-finite initial guess",
             &result);
      return result;
    }
    return options_.backend == NtgBackend::kSqp ? SolveSqp(start) : SolveAl(start);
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

NtgResult NtgSolver::SolveSqp(std::chrono::steady_clock::time_point start) {
  NtgResult result;
  Backend& b = *backend_;
  NtgEvaluator& e = *evaluator_;
  if (!options_.keep_multipliers) ResetMultipliers();
  int al_outer = 0, al_inner = 0;
  if (b.cold && options_.sqp_cold_start_al_tolerance > 0.0) {
    // Cold start: a loose augmented Lagrangian solve first. Its penalty path finds the
    // basin the AL back end finds (from a poor guess the SQP can converge to another,
    // worse local minimum), and its multipliers seed the second-order model.
    NtgOptions& o = options_;
    const double tol = o.constraint_tolerance;
    o.constraint_tolerance = std::max(tol, o.sqp_cold_start_al_tolerance);
    NtgResult al = SolveAl(start);
    o.constraint_tolerance = tol;
    // Out of time already: the next Solve() is a cold start again, from this iterate.
    if (al.status == NtgStatus::kTimeLimit) return al;
    al_outer = al.outer_iterations;
    al_inner = al.inner_iterations;
    if (al.status == NtgStatus::kNumericalFailure) ResetMultipliers();
  }
  b.cold = false;
  const RawConstraintsScope raw(&e);
  const int n = e.NumVariables();
  const int m_r = e.NumCostResiduals();
  const int m_g = e.NumConstraintRows();
  const int n_eq = static_cast<int>(b.eq_rows.size());
  const int n_in = static_cast<int>(b.in_rows.size());

  // Cost, max violation and l1 violation from the raw residual vector.
  auto stats = [&](const Eigen::VectorXd& res, double* cost, double* max_viol, double* l1) {
    *cost = 0.5 * res.head(m_r).squaredNorm();
    *max_viol = 0.0;
    *l1 = 0.0;
    for (int k = 0; k < m_g; ++k) {
      const double g = res(m_r + k);
      const double viol = std::max({0.0, g - b.upper(k), b.lower(k) - g});
      *max_viol = std::max(*max_viol, viol);
      *l1 += viol;
    }
  };
  auto evaluate = [&](const Eigen::VectorXd& v, Eigen::VectorXd* res, Eigen::MatrixXd* jac) {
    return e.EvaluateColMajor(v.data(), res->data(), jac->data()) && res->allFinite() &&
           jac->allFinite();
  };
  auto evaluate_values = [&](const Eigen::VectorXd& v, Eigen::VectorXd* res) {
    return e.EvaluateColMajor(v.data(), res->data(), nullptr) && res->allFinite();
  };
  if (!evaluate(b.v, &b.res, &b.jac)) {
    Finish(e, b.v, start, NtgStatus::kNumericalFailure, "non-finite residuals at the guess", &result);
    return result;
  }

  Eigen::MatrixXd h(n, n), a_eq(n_eq, n), a_in(n_in, n);
  Eigen::VectorXd q(n), b_eq(n_eq), b_in(n_in);
  // QP right-hand sides for constraint values g (g = g(v), or g(v + d) - G d for the
  // second-order correction).
  auto fill_rhs = [&](const Eigen::VectorXd& g) {
    for (int i = 0; i < n_eq; ++i) b_eq(i) = b.lower(b.eq_rows[i]) - g(b.eq_rows[i]);
    for (int i = 0; i < n_in; ++i) {
      const auto [row, sign] = b.in_rows[i];
      b_in(i) = sign > 0 ? b.lower(row) - g(row) : g(row) - b.upper(row);
    }
  };
  double rho = 0.0;          // l1 merit penalty
  double rho_regular = 0.0;  // the part of rho from non-elastic QP multipliers
  double rho_al = 0.0;       // augmented-Lagrangian merit penalty
  double damping = options_.sqp_damping;  // LM parameter u: H = J'J + u D
  double damping_growth = 2.0;
  double cost = 0.0, max_viol = 0.0, l1 = 0.0;
  stats(b.res, &cost, &max_viol, &l1);
  std::string failure;
  Eigen::MatrixXd jtj(n, n), h_model(n, n), curvature(n, n);
  Eigen::VectorXd q_qp(n);
  Eigen::MatrixXd h_damped(n, n);  // h before any sigma term
  Eigen::MatrixXd h_eq(n, n);      // h with the equalities' sigma term only
  Eigen::VectorXd q_eq(n);
  std::vector<int> augmented;  // the bound rows in the sigma term (active in the last QP)
  // The last resort for an indefinite model: its eigenvalues clipped at a floor.
  auto clip = [](Eigen::MatrixXd* hm) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(*hm);
    HARRIER_SQP_TRACE("  clip: min eig %.3g max %.3g\n", eig.eigenvalues().minCoeff(), eig.eigenvalues().maxCoeff());
    const double floor = 1e-8 * std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff());
    *hm = eig.eigenvectors() * eig.eigenvalues().cwiseMax(floor).asDiagonal() * eig.eigenvectors().transpose();
  };
  Eigen::VectorXd scale(n), g(m_g);
  bool relinearise = true;
  bool use_curvature = false;
  double last_step = kInf;  // |accepted step|_inf

  const double budget_s = options_.max_solve_time_s;
  bool timed_out = false;
  for (int it = 1; it <= options_.sqp_max_iterations; ++it) {
    if (budget_s > 0.0 && SecondsSince(start) >= budget_s) {
      failure = "time limit of " + std::to_string(budget_s) + " s at SQP iteration " + std::to_string(it);
      timed_out = true;
      break;
    }
    result.outer_iterations = it;
    const auto jg = b.jac.bottomRows(m_g);
    if (relinearise) {
      const auto jr = b.jac.topRows(m_r);
      // J'J: the symmetric rank update computes one triangle (half the product's work).
      jtj.setZero();
      jtj.selfadjointView<Eigen::Lower>().rankUpdate(jr.transpose());
      jtj.triangularView<Eigen::StrictlyUpper>() = jtj.transpose();
      scale = jtj.diagonal().cwiseMax(1e-6).cwiseMin(1e32);  // Marquardt scaling, as TinySolver
      q.noalias() = jr.transpose() * b.res.head(m_r);
      for (int i = 0; i < n_eq; ++i) a_eq.row(i) = jg.row(b.eq_rows[i]);
      for (int i = 0; i < n_in; ++i) a_in.row(i) = b.in_rows[i].second * jg.row(b.in_rows[i].first);
      g = b.res.tail(m_g);
      relinearise = false;
      h_model = jtj;
      // Second-order model only with multipliers of a sensible size (far from a solution,
      // nearly inconsistent linearisations give huge ones): else Gauss-Newton.
      // Near convergence (last step below 1e-3 (1 + |v|)) the previous S is reused: it
      // is a model only, and the differencing is a third of an iteration.
      const bool reuse = use_curvature && last_step < 1e-3 * (1.0 + b.v.lpNorm<Eigen::Infinity>());
      use_curvature = options_.sqp_second_order &&
                      e.lambda.lpNorm<Eigen::Infinity>() <= 1e2 * (1.0 + q.lpNorm<Eigen::Infinity>()) &&
                      (reuse || e.LagrangianCurvature(b.v.data(), e.lambda, &curvature));
      if (use_curvature) h_model += curvature;
    }
    h = h_model;
    h.diagonal() += damping * scale;
    fill_rhs(g);
    std::vector<int> active = b.sqp_active;
    // The QP needs a positive definite H, the Lagrangian's Hessian is only positive on the
    // equalities' null space near a regular minimum. Adding 1/2 sigma |A_eq d - b_eq|^2
    // changes neither the QP's solution nor its multipliers; if that is not enough, the
    // iteration is Gauss-Newton (or, with sqp_indefinite_gauss_newton off, clipped).
    q_qp = q;
    double sigma = 0.0;
    augmented.clear();
    // The sigma term 1/2 sigma sum_k |a_k'd - b_k|^2 / |a_k|^2 over the equalities and the
    // bound rows `rows`: its quadratic part is added to h by augment(), its linear part is
    // q - sigma sum_k b_k a_k / |a_k|^2 (also for the second-order correction's b).
    auto sigma_linear = [&](const std::vector<int>& rows) {
      Eigen::VectorXd out = q;
      if (sigma == 0.0) return out;
      for (int i = 0; i < n_eq; ++i) {
        out.noalias() -= sigma / std::max(1e-12, a_eq.row(i).squaredNorm()) * b_eq(i) * a_eq.row(i).transpose();
      }
      for (const int i : rows) {
        out.noalias() -= sigma / std::max(1e-12, a_in.row(i).squaredNorm()) * b_in(i) * a_in.row(i).transpose();
      }
      return out;
    };
    // h = h_damped + the sigma term for `rows`, sigma = base, 100 base, 1e4 base until the
    // Cholesky factorisation succeeds.
    double base = 0.0;
    auto augment = [&](const std::vector<int>& rows) {
      for (int tries = 0; tries < 3; ++tries) {
        sigma = base * std::pow(1e2, tries);
        h = h_damped;
        for (int i = 0; i < n_eq; ++i) {
          h.noalias() += sigma / std::max(1e-12, a_eq.row(i).squaredNorm()) * a_eq.row(i).transpose() * a_eq.row(i);
        }
        for (const int i : rows) {
          h.noalias() += sigma / std::max(1e-12, a_in.row(i).squaredNorm()) * a_in.row(i).transpose() * a_in.row(i);
        }
        q_qp = sigma_linear(rows);
        if (Eigen::LLT<Eigen::MatrixXd>(h).info() == Eigen::Success) return true;
      }
      return false;
    };
    double sigma_eq = 0.0;
    auto use_eq_model = [&]() {  // back to h with the equalities' sigma term only
      h = h_eq;
      q_qp = q_eq;
      sigma = sigma_eq;
    };
    if (use_curvature) {
      // The Lagrangian's Hessian need only be positive on the equalities' null space
      // (near a regular minimum): 1/2 sigma |A_eq d - b_eq|^2 is added, which changes
      // neither the QP's solution nor its multipliers.
      base = 1e2 * (1.0 + h_model.diagonal().maxCoeff());
      h_damped = h;
      bool pd = Eigen::LLT<Eigen::MatrixXd>(h).info() == Eigen::Success;
      if (!pd && n_eq > 0) pd = augment({});
      h_eq = h;
      q_eq = q_qp;
      sigma_eq = sigma;
      // With bounds active the Hessian need only be positive on the null space of the
      // equalities and those bounds: their rows join the sigma term, which is exact while
      // the QP keeps them active (checked after the QP).
      if (!pd && options_.sqp_augment_active_bounds && !active.empty()) {
        pd = augment(active);
        if (pd) {
          augmented = active;
        } else {
          use_eq_model();
        }
      }
      if (!pd && options_.sqp_indefinite_gauss_newton) {
        // This iteration's model is Gauss-Newton (positive definite with the damping):
        // a clipped Lagrangian Hessian can be a worse model than none (docs/ntg.md).
        h_model = jtj;
        h = jtj;
        h.diagonal() += damping * scale;
        q_qp = q;
        sigma = 0.0;
        use_curvature = false;
      } else if (!pd) {
        clip(&h);
      }
    }
    const std::vector<int> active_start = active;
    DenseQpResult qp = SolveDenseQp(h, q_qp, a_eq, b_eq, a_in, b_in, &active);
    result.inner_iterations += qp.iterations;
    if (!augmented.empty()) {
      // A bound the QP dropped was not in the null space the sigma term assumed, so this
      // model was not the Lagrangian's: solve again with the equalities' term, clipped.
      // (Measured against Gauss-Newton here, and against augmenting again with the bounds
      // kept: each moved the slow solves, neither removed them; docs/ntg.md "Session 6".)
      bool kept = qp.ok;
      for (const int i : augmented) kept = kept && std::find(active.begin(), active.end(), i) != active.end();
      if (!kept) {
        HARRIER_SQP_TRACE("  augmented bounds left the active set\n");
        augmented.clear();
        use_eq_model();
        clip(&h);
        active = active_start;
        qp = SolveDenseQp(h, q_qp, a_eq, b_eq, a_in, b_in, &active);
        result.inner_iterations += qp.iterations;
      }
    }
    double elastic_penalty = 0.0;
    if (!qp.ok && n_in > 0) {
      // Inconsistent linearisation (far from a solution): elastic inequality rows.
      // Its step is not limited by the constraints: damped harder (u >= 0.1), or far from
      // a solution it jumps to another basin.
      elastic_penalty = std::max(1e4, 10.0 * rho_regular);
      h.diagonal() += std::max(0.0, 0.1 - damping) * scale;
      qp = SolveElasticQp(h, q_qp, a_eq, b_eq, a_in, b_in, elastic_penalty, &active);
      result.inner_iterations += qp.iterations;
    }
    if (!qp.ok) {
      failure = "QP infeasible or singular at SQP iteration " + std::to_string(it);
      break;
    }
    b.sqp_active = active;
    // Multipliers in the AL convention (grad J + G' lambda = 0). An elastic QP's are
    // penalty-sized, no guide to the curvature: the next model is Gauss-Newton.
    e.lambda.setZero();
    if (elastic_penalty == 0.0) {
      for (int i = 0; i < n_eq; ++i) e.lambda(b.eq_rows[i]) -= qp.u_eq(i);
      for (int i = 0; i < n_in; ++i) e.lambda(b.in_rows[i].first) -= b.in_rows[i].second * qp.u_in(i);
    }
    const Eigen::VectorXd& d = qp.x;
    const double pred = -(q.dot(d) + 0.5 * d.dot(h_model * d));  // predicted decrease of J
    HARRIER_SQP_TRACE("it %d cost %.9g viol %.3g |d| %.3g pred %.3g u %.3g act %zu qpit %d\n", it, cost, max_viol, d.lpNorm<Eigen::Infinity>(), pred, damping, b.sqp_active.size(), qp.iterations);
    const double pred_merit_now = pred + rho * l1;
    // (A small step under heavy damping is no evidence of a stationary point.)
    if (max_viol <= options_.constraint_tolerance && damping <= 1.0 &&
        (d.lpNorm<Eigen::Infinity>() <= options_.sqp_step_tolerance * (1.0 + b.v.lpNorm<Eigen::Infinity>()) ||
         pred_merit_now <= options_.sqp_function_tolerance * (1.0 + cost))) {
      result.cost = cost;
      result.max_violation = max_viol;
      result.outer_iterations += al_outer;
      result.inner_iterations += al_inner;
      Finish(e, b.v, start, NtgStatus::kConverged, "", &result);
      HARRIER_SQP_TRACE("CONVERGED %d its %.0f us\n", it, 1e6 * result.solve_time_s);
      return result;
    }
    const double u_max = std::max(qp.u_eq.size() ? qp.u_eq.lpNorm<Eigen::Infinity>() : 0.0,
                                  qp.u_in.size() ? qp.u_in.lpNorm<Eigen::Infinity>() : 0.0);
    if (elastic_penalty == 0.0) rho_regular = std::max(rho_regular, 1.5 * u_max + 1e-6);
    rho = std::max({rho, rho_regular, elastic_penalty});
    const double merit0 = cost + rho * l1;
    // The QP step meets the linearised rows (up to the elastic slacks).
    const double pred_merit = pred + rho * (l1 - qp.slack_l1);
    // The second merit: the augmented Lagrangian J + psi(g) with the new multipliers (PHR
    // form, penalty rho_al). Near a solution the tangential steps regenerate a violation
    // of O(|d|^2), which the l1 merit charges at rho (its Maratos effect: ratios of
    // 0.4-0.55 that freeze the damping); the AL merit charges it through lambda'g, which
    // the second-order model (the Lagrangian curvature) predicts, so its ratio goes to 1.
    // rho_al doubles until its predicted decrease is positive and >= rho_al sum c^2 / 4.
    double pred_al = -1.0;
    if (elastic_penalty == 0.0) {
      const Eigen::VectorXd g_lin = g + jg * d;
      double c2 = 0.0;
      for (int k = 0; k < m_g; ++k) {
        const double c = std::max({0.0, g(k) - b.upper(k), b.lower(k) - g(k)});  // |g - b| on an equality
        c2 += c * c;
      }
      // rho_al only grows (at most 60 doublings an iteration); an iteration where no penalty
      // passes the test leaves it as it was and is judged on the l1 merit alone.
      double rho_try = std::max(rho_al, 1e-6);
      for (int tries = 0; tries < 60; ++tries, rho_try *= 2.0) {
        const double p = pred + AugmentedLagrangianTerm(g, e.lambda, b.lower, b.upper, rho_try) -
                         AugmentedLagrangianTerm(g_lin, e.lambda, b.lower, b.upper, rho_try);
        if (p > 0.0 && p >= 0.25 * rho_try * c2) {
          pred_al = p;
          rho_al = rho_try;
          break;
        }
      }
    }
    const double merit0_al =
        pred_al > 0.0 ? cost + AugmentedLagrangianTerm(g, e.lambda, b.lower, b.upper, rho_al) : 0.0;
    // Trial step: accepted when either merit falls by a fraction of its model's
    // prediction; the larger ratio drives the damping.
    double ratio = -1.0;
    // values_first: the Jacobian only once the step is accepted (for the trial points that
    // are often rejected: the second-order correction's and the backtracking's).
    auto try_step = [&](const Eigen::VectorXd& step, bool values_first) {
      const Eigen::VectorXd v_trial = b.v + step;
      if (values_first ? !evaluate_values(v_trial, &b.res_trial)
                       : !evaluate(v_trial, &b.res_trial, &b.jac_trial)) {
        return false;
      }
      double c_t = 0.0, mv_t = 0.0, l1_t = 0.0;
      stats(b.res_trial, &c_t, &mv_t, &l1_t);
      ratio = (merit0 - (c_t + rho * l1_t)) / std::max(pred_merit, 1e-300);
      if (pred_al > 0.0) {
        const double merit_al =
            c_t + AugmentedLagrangianTerm(b.res_trial.tail(m_g), e.lambda, b.lower, b.upper, rho_al);
        HARRIER_SQP_TRACE("  ratio l1 %.3g al %.3g\n", ratio, (merit0_al - merit_al) / pred_al);
        ratio = std::max(ratio, (merit0_al - merit_al) / pred_al);
      }
      if (!(ratio > 1e-4)) return false;
      if (values_first && !evaluate(v_trial, &b.res_trial, &b.jac_trial)) return false;
      b.v = v_trial;
      b.res.swap(b.res_trial);
      b.jac.swap(b.jac_trial);
      cost = c_t;
      max_viol = mv_t;
      l1 = l1_t;
      return true;
    };
    const Eigen::VectorXd v_before = b.v;
    bool accepted = pred_merit > 0.0 && try_step(d, false);
    bool full_step = accepted;
    if (!accepted && pred_merit > 0.0 && l1 > 0.0 && b.res_trial.allFinite()) {
      // Second-order correction: the same QP with the constraints linearised through the
      // values at v + d (counters the Maratos effect of the l1 merit).
      const Eigen::VectorXd g_soc = b.res_trial.tail(m_g) - jg * d;
      fill_rhs(g_soc);
      std::vector<int> active_soc = b.sqp_active;
      // The sigma term's linear part follows the corrected right-hand side.
      const Eigen::VectorXd q_soc = sigma_linear(augmented);
      const DenseQpResult soc = SolveDenseQp(h, q_soc, a_eq, b_eq, a_in, b_in, &active_soc);
      result.inner_iterations += soc.iterations;
      if (soc.ok) accepted = full_step = try_step(soc.x, true);
    }
    // Backtracking along d (Armijo on the merit). The linearised constraints fix the part
    // of d that restores feasibility whatever the damping, so damping alone cannot
    // shorten a step that the constraints' curvature spoils.
    const double slope = q.dot(d) - rho * (l1 - qp.slack_l1);  // merit directional derivative
    for (double alpha = 0.5; !accepted && slope < 0.0 && alpha >= 1e-3; alpha *= 0.5) {
      const Eigen::VectorXd v_trial = b.v + alpha * d;
      if (!evaluate_values(v_trial, &b.res_trial)) continue;
      double c_t = 0.0, mv_t = 0.0, l1_t = 0.0;
      stats(b.res_trial, &c_t, &mv_t, &l1_t);
      if (!(c_t + rho * l1_t <= merit0 + 1e-4 * alpha * slope)) continue;
      if (!evaluate(v_trial, &b.res_trial, &b.jac_trial)) continue;
      b.v = v_trial;
      b.res.swap(b.res_trial);
      b.jac.swap(b.jac_trial);
      cost = c_t;
      max_viol = mv_t;
      l1 = l1_t;
      accepted = true;
    }
    HARRIER_SQP_TRACE("  accepted %d full %d ratio %.3g rho %.3g\n", accepted ? 1 : 0, full_step ? 1 : 0, ratio, rho);
    if (accepted) {
      relinearise = true;
      last_step = (b.v - v_before).lpNorm<Eigen::Infinity>();
      if (full_step) {
        // Levenberg-Marquardt update of the damping (as ceres::TinySolver).
        const double t = 2.0 * std::min(ratio, 1.0) - 1.0;
        damping = std::max(damping * std::max(1.0 / 3.0, 1.0 - t * t * t), 1e-12);
        damping_growth = 2.0;
      } else {
        damping = std::min(std::max(damping * 8.0, 1e-3), 1e8);
      }
    } else {
      damping *= damping_growth;
      damping_growth *= 2.0;
      if (!(damping < 1e8)) {
        failure = "no acceptable step at SQP iteration " + std::to_string(it);
        break;
      }
    }
  }
  if (failure.empty()) failure = "SQP iterations exhausted";
  result.outer_iterations += al_outer;
  result.inner_iterations += al_inner;
  HARRIER_SQP_TRACE("FAIL %s\n", failure.c_str());
  result.cost = cost;
  result.max_violation = max_viol;
  if (timed_out || !options_.sqp_fallback) {
    Finish(e, b.v, start, timed_out ? NtgStatus::kTimeLimit : NtgStatus::kMaxIterations,
           failure + ": max violation " + std::to_string(max_viol), &result);
    return result;
  }
  // Fallback: the augmented Lagrangian from the SQP's last iterate and multipliers.
  e.raw_constraints = false;
  const int sqp_iterations = result.outer_iterations;
  const int qp_iterations = result.inner_iterations;
  b.sqp_active.clear();
  ResetMultipliers();  // the QP multipliers of a failed SQP are no guide
  NtgResult al = SolveAl(start);
  al.outer_iterations += sqp_iterations;
  al.inner_iterations += qp_iterations;
  al.message = "sqp: " + failure + "; augmented Lagrangian fallback" +
               (al.message.empty() ? "" : ": " + al.message);
  return al;
}

NtgResult NtgSolver::SolveAl(std::chrono::steady_clock::time_point start) {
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

}  // namespace harrier::ntg
