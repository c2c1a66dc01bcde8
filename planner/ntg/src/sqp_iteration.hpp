#pragma once
// Internal: the iterations of the SQP back end (NtgBackend::kSqp, described in
// harrier/ntg/solver.hpp; the QP in sqp.hpp): the state one SolveSqp() call's iterations
// share, each step one function (sqp_iteration.cpp). The real-time iteration's two
// phases (real_time.hpp) are the same iteration split at its QP (real_time.cpp).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "harrier/ntg/solver.hpp"
#include "solve_context.hpp"
#include "sqp.hpp"

namespace harrier::ntg {

class NtgEvaluator;

class SqpIteration {
 public:
  /// Iterations on state->v with the evaluator's raw constraint rows. multipliers: the
  /// Lagrangian's (the augmented Lagrangian back end's vector), read for the curvature
  /// and the merit and overwritten with each QP's. The counters go to *result.
  SqpIteration(const NtgOptions& options, const SolveContext& context, const NtgEvaluator& evaluator,
               SolverState* state, Eigen::VectorXd* multipliers, NtgResult* result);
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
  const SolveContext context_;
  const NtgEvaluator& e_;
  SolverState& b_;
  Eigen::VectorXd& lambda_;
  NtgResult* result_;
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

}  // namespace harrier::ntg
