#pragma once
// Internal: the kSqp back end on a problem without constraint rows (NtgSolver::Solve):
// Levenberg-Marquardt on the Gauss-Newton model, no QP.
#include "harrier/ntg/solver.hpp"

namespace harrier::ntg {

class NtgEvaluator;
struct SolveContext;
struct SolverState;

/// From state->v, with the SQP's stopping rules (options.sqp_*) and the context's budget.
NtgResult SolveLeastSquares(const NtgOptions& options, const SolveContext& context,
                            const NtgEvaluator& evaluator, SolverState* state);

}  // namespace harrier::ntg
