#pragma once
// Peer comparator for NTG: the same optimal control problems solved by direct
// collocation (Hargraves & Paris 1987; paper sec. 4.1) with IPOPT.
//
// Grid: the N nodes t_i = i T / (N - 1), i = 0..N-1 -- the NTG breakpoints of the same
// problem. Variables w = (x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, [T]). States are cubic
// Hermite polynomials between nodes, inputs linear; each interval k of length h = T/(N-1)
// has one defect at its midpoint (Hermite-Simpson, compressed form):
//
//   f_i = f(x_i, u_i),  x_c = (x_k + x_{k+1}) / 2 + h (f_k - f_{k+1}) / 8,  u_c = (u_k + u_{k+1}) / 2
//   Delta_k = x_{k+1} - x_k - h / 6 (f_k + 4 f(x_c, u_c) + f_{k+1}) = 0
//
// which is Hargraves and Paris' x_c' - f(x_c, u_c) = 0 multiplied by -2h/3.
// Cost: the trapezoidal rule over the nodes (the NTG quadrature), int L dt ~ h sum w_i L_i,
// plus the terminal cost. Initial state (and a tied initial input) and final states are
// fixed through variable bounds, input bounds hold at every node (as NTG's at every
// breakpoint), other final conditions are constraint rows.
//
// Derivatives: exact. The Jacobian by forward-mode Jets and the Hessian of the Lagrangian by
// second-order forward mode, both per interval, assembled sparse. IPOPT settings: MUMPS,
// tol = constr_viol_tol = compl_inf_tol = the NTG constraint tolerance (1e-6); one
// IpoptApplication kept alive; warm solves restart from the previous primal and dual values
// (warm_start_init_point, mu_init 1e-6). Solve() never throws.
#include <Eigen/Core>
#include <memory>
#include <string>

#include "harrier/examples/min_time.hpp"
#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/examples/van_der_pol.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::collocation {

struct CollocationOptions {
  double tolerance = 1e-6;         // IPOPT tol, constr_viol_tol and compl_inf_tol
  int max_iterations = 3000;
  bool exact_hessian = true;       // false: IPOPT's limited-memory quasi-Newton Hessian
  double warm_mu_init = 1e-6;      // barrier parameter of a warm start
  double warm_bound_push = 1e-9;   // warm_start_bound_push and _mult_bound_push
  int print_level = 0;             // IPOPT's print_level (0: silent)

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

enum class CollocationStatus {
  kConverged,      // IPOPT Solve_Succeeded (or Solved_To_Acceptable_Level)
  kInfeasible,     // IPOPT detected local infeasibility
  kMaxIterations,
  kFailed,         // any other IPOPT return code
};
const char* ToString(CollocationStatus status);

struct CollocationResult {
  CollocationStatus status = CollocationStatus::kFailed;
  std::string message;          // IPOPT's return code
  double cost = 0.0;            // objective (trapezoid + terminal)
  double max_violation = 0.0;   // max |defect| and final-constraint violation
  int iterations = 0;           // IPOPT iterations
  double solve_time_s = 0.0;    // wall time of the IPOPT call
  double horizon_s = 0.0;       // T (optimised when the final time is free)
  Eigen::VectorXd times_s;      // node times
  Eigen::MatrixXd states;       // N x nx, row i at t_i (absolute coordinates)
  Eigen::MatrixXd inputs;       // N x nu
  bool ok() const { return status == CollocationStatus::kConverged; }
};

/// NTG's van der Pol problem (van_der_pol.hpp) with states (x1, x2) and input u.
class VanDerPolCollocation {
 public:
  /// num_nodes = 0: the config's breakpoints. Throws std::invalid_argument on a bad config.
  VanDerPolCollocation(const examples::VanDerPolConfig& config, int num_nodes = 0,
                       const CollocationOptions& options = {});
  ~VanDerPolCollocation();
  /// Cold start (x1 constant at x1(0), x2 = u = 0) or, when warm, from the previous solution.
  CollocationResult Solve(bool warm = false);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The unconstrained PVTOL regulation (examples::MakePvtolRegulation) with states
/// (x, y, theta, x', y', theta') and inputs (f1, f2); the start state fixed, the end free.
class PvtolRegulationCollocation {
 public:
  /// Throws std::invalid_argument on a bad config.
  explicit PvtolRegulationCollocation(const examples::PvtolRegulationConfig& config,
                                      const CollocationOptions& options = {});
  ~PvtolRegulationCollocation();
  /// The start hover at (x0, y0) for the next solve.
  void SetStart(double x0_m, double y0_m);
  /// Cold start (every node at the start hover) or, when warm, from the previous solution.
  CollocationResult Solve(bool warm = false);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The paper's hover MPC (hover_mpc.hpp) on the ducted fan of eq. (20)
/// (model::DuctedFanAccelerations), states (x, z, theta, x', z', theta'), inputs
/// (F_Xb, F_Zb), the same cost q, CLF terminal cost, input bounds and initial-input tie.
class HoverMpcCollocation {
 public:
  /// Throws std::invalid_argument on a bad config or CLF.
  explicit HoverMpcCollocation(const planner::HoverMpcConfig& config, const CollocationOptions& options = {});
  ~HoverMpcCollocation();
  /// Receding-horizon solve as HoverMpc::Solve: warm (previous solution
  /// interpolated at t + dt, duals kept) when a previous solve succeeded and 0 <= dt < T.
  CollocationResult Solve(double t_s, const model::StateVector& x0,
                          const model::InputVector& u_prev_at_t0, const planner::HoverTarget& target);
  /// The next Solve() is a cold start.
  void Reset();
  const planner::HoverClf& clf() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The paper's minimum-time problem (min_time.hpp): free T, hover to hover, input bounds.
class MinTimeCollocation {
 public:
  explicit MinTimeCollocation(const examples::MinTimeConfig& config, const CollocationOptions& options = {});
  ~MinTimeCollocation();
  /// New end position (hover) for the next solve.
  void SetFinalPosition(double xf_m, double zf_m);
  /// Cold: ramps over horizon_guess_s, hover inputs. Warm: from the previous solution.
  CollocationResult Solve(bool warm = false);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace harrier::collocation
