#pragma once
// Internal: a small dense Gauss-Newton SQP for
//
//   min_v  1/2 |r(v)|^2   s.t.  lb <= g(v) <= ub   (lb_k == ub_k: an equality row)
//
// for the NTG back end NtgBackend::kSqp (ntg_solver.hpp). Sizes here are tiny (n <= ~40
// variables, <= ~80 constraint rows), so everything is dense.
//
// Iteration k at v, with J = dr/dv, G = dg/dv:
//   QP:     min_d 1/2 d'(J'J + delta I) d + (J'r)'d
//           s.t.  G_k d  = lb_k - g_k                  (equality rows)
//                 lb_k - g_k <= G_k d <= ub_k - g_k    (inequality rows, each finite side)
//           solved by the dual active-set method of Goldfarb and Idnani (1983), started
//           from the previous iteration's (or solve's) active set.
//   Merit:  phi(v) = 1/2 |r|^2 + rho sum_k viol_k(v), rho >= 1.5 max |lambda_QP|;
//           backtracking (Armijo, 1e-4) along d, with one second-order correction step
//           (the same QP with the constraint values at v + d) when the full step fails.
//   Stop:   max violation <= tolerance and |d|_inf <= step_tolerance (1 + |v|_inf).
#include <Eigen/Core>
#include <vector>

namespace harrier::ntg {

/// Solve min 1/2 x'Hx + q'x s.t. A_eq x = b_eq, A_in x >= b_in (H symmetric positive
/// definite). active_in: indices into the inequality rows to start from (warm start),
/// overwritten with the final active set. Returns false when infeasible or singular.
/// u_eq, u_in: multipliers (H x + q = A_eq' u_eq + A_in' u_in, u_in >= 0).
struct DenseQpResult {
  Eigen::VectorXd x;
  Eigen::VectorXd u_eq;
  Eigen::VectorXd u_in;
  int iterations = 0;
  bool ok = false;
  double slack_l1 = 0.0;  // SolveElasticQp: sum of the inequality slacks
};
DenseQpResult SolveDenseQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                           const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                           const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                           std::vector<int>* active_in);

/// Elastic mode for an infeasible QP: the inequality rows become A_in x + s >= b_in,
/// s >= 0, and penalty * sum(s) + 1/2 eps |s|^2 joins the objective (l1 exact penalty).
/// x, u_eq, u_in as above (u_in <= penalty); active_in is reset.
DenseQpResult SolveElasticQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                             const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                             const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                             double penalty, std::vector<int>* active_in);

}  // namespace harrier::ntg
