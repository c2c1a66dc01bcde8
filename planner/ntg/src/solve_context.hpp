#pragma once
// Internal: what NtgSolver's back ends share. SolveContext is what varies per Solve()
// call (its start and wall-clock budget), passed down to the back ends; SolverState is
// what stays from one call to the next besides the multipliers (those are the augmented
// Lagrangian back end's, augmented_lagrangian.hpp).
#include <Eigen/Core>
#include <chrono>
#include <string>
#include <utility>
#include <vector>

#include "harrier/ntg/solver.hpp"

namespace harrier::ntg {

class NtgEvaluator;

inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

struct SolveContext {
  std::chrono::steady_clock::time_point start;
  double budget_s = 0.0;  // wall-clock budget of the call [s]; 0 = none

  /// When the budget ends (never without one): the QPs stop there too.
  std::chrono::steady_clock::time_point Deadline() const {
    if (!(budget_s > 0.0)) return std::chrono::steady_clock::time_point::max();
    return start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(budget_s));
  }
  /// Status, message, horizon, trajectory at v and the time since start, into *result.
  void Finish(const NtgEvaluator& e, const Eigen::VectorXd& v, NtgStatus status, std::string message,
              NtgResult* result) const;
};

/// The variables, the constraint rows as QP rows (fixed per problem, so active sets carry
/// over between iterations and solves), the active set of the last QP, and the SQP's
/// evaluation scratch.
struct SolverState {
  /// Zero variables (log T of the problem's horizon when the final time is free).
  explicit SolverState(const NtgEvaluator& e);

  Eigen::VectorXd v;  // resized never: a ceres::Problem holds this memory
  Eigen::VectorXd lower, upper;
  std::vector<int> eq_rows;
  std::vector<std::pair<int, double>> in_rows;  // (row, +1: g >= lb, -1: g <= ub)
  std::vector<int> sqp_active;
  bool cold = true;  // no multipliers yet (construction or ResetMultipliers())
  // Scratch of the SQP and least-squares iterations.
  Eigen::VectorXd res, res_trial;
  Eigen::MatrixXd jac, jac_trial;
};

}  // namespace harrier::ntg
