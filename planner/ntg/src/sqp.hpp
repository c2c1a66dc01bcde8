#pragma once
// Internal: the dense convex QP of the SQP back end (NtgBackend::kSqp; its iteration is
// in solver.cpp, described in harrier/ntg/solver.hpp). Sizes here are tiny (n <= ~40
// variables, <= ~80 constraint rows), so everything is dense.
//
//   min_x 1/2 x'Hx + q'x   s.t.  A_eq x = b_eq,  A_in x >= b_in   (H positive definite)
//
// by the dual active-set method of Goldfarb and Idnani (1983), started from a given
// active set (the previous iteration's or solve's).
#include <cstdio>
#include <chrono>
#include <memory>
#include <vector>

#include <Eigen/Core>

// Developer trace of the SQP iterations: build with -DHARRIER_SQP_TRACE_ON.
#ifdef HARRIER_SQP_TRACE_ON
#define HARRIER_SQP_TRACE(...) std::fprintf(stderr, __VA_ARGS__)
#else
#define HARRIER_SQP_TRACE(...) ((void)0)
#endif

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
  bool timed_out = false;  // the deadline passed
};
/// deadline: past it the QP gives up (ok false, timed_out true); a dense QP with many
/// inequality rows can need many factorisations, and the solve's time budget must hold.
DenseQpResult SolveDenseQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                           const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                           const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                           std::vector<int>* active_in,
                           std::chrono::steady_clock::time_point deadline =
                               std::chrono::steady_clock::time_point::max());

/// SolveDenseQp in two parts, for a real-time iteration whose H and rows are known before
/// its right-hand sides: Prepare() factors H, scales the normals and (given the warm start)
/// factors its active set; Solve() takes q and b. Solve() after Prepare() computes what
/// SolveDenseQp computes, in the same order.
class PreparedDenseQp {
 public:
  PreparedDenseQp();
  ~PreparedDenseQp();
  PreparedDenseQp(PreparedDenseQp&&) noexcept;
  PreparedDenseQp& operator=(PreparedDenseQp&&) noexcept;
  /// False when H is not positive definite. warm (may be null): the active set Solve()
  /// will start from.
  bool Prepare(const Eigen::MatrixXd& h, const Eigen::MatrixXd& a_eq, const Eigen::MatrixXd& a_in,
               const std::vector<int>* warm);
  DenseQpResult Solve(const Eigen::VectorXd& q, const Eigen::VectorXd& b_eq, const Eigen::VectorXd& b_in,
                      std::vector<int>* active_in,
                      std::chrono::steady_clock::time_point deadline =
                          std::chrono::steady_clock::time_point::max()) const;
  bool ok() const { return ok_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool ok_ = false;
};

/// Elastic mode for an infeasible QP: the inequality rows become A_in x + s >= b_in,
/// s >= 0, and penalty sum(s) + 1/2 eps |s|^2 joins the objective: a slack per row (l1
/// exact penalty) while there are at most 2n rows, else one slack for all rows
/// (l-infinity), which keeps the QP at n + 1 variables. x, u_eq, u_in as above
/// (u_in <= penalty); slack_l1 is the rows' l1 violation at x; active_in is reset.
DenseQpResult SolveElasticQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                             const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                             const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                             double penalty, std::vector<int>* active_in,
                             std::chrono::steady_clock::time_point deadline =
                                 std::chrono::steady_clock::time_point::max());

}  // namespace harrier::ntg
