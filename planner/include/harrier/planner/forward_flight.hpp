#pragma once
// The paper's forward flight mode (sec. 5.2): the operator commands a forward velocity v
// and an altitude z_c, and every delta = 2 s the planner solves, from the newest estimate,
// the minimum-time problem to steady level flight at (v, z_c):
//
//   min T + 1/2 w int |u - u_v|^2 dt  s.t. Phi(Z(t_i)) = 0,  F_Xb^min <= F_Xb(t_i) <= F_Xb^max,
//               F_Zb^min <= F_Zb(t_i) <= F_Zb^max,  |z(t_i) - z_c| <= max_z_excursion_m
//   x, z, theta and their rates at t = 0 from the estimate (eliminated exactly; with
//   tie_initial_input also x''(0), z''(0) from the previous plan's input, as in hover)
//   z(T) = z_c, z'(T) = z''(T) = 0, theta(T) = theta_v, theta'(T) = 0, x'(T) = v, x''(T) = 0
//
// theta_v is the pitch of steady flight at v (model/steady_flight.hpp); x(T) is free. The
// default parameterization is the paper's: x, z, theta each 4 intervals of order 6 (12
// coefficients), T free: 37 variables; 21 breakpoints. After T the vehicle flies on at
// (v, z_c, theta_v): the plan's steady extension, which the tracker follows until the next
// plan (tracker/mode_manager.hpp).
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/hover_mpc.hpp"

namespace harrier::planner {

/// The operator's sticks: forward velocity [m/s] and altitude (world z, down) [m].
struct ForwardFlightCommand {
  double velocity_mps = 0.0;
  double z_m = 0.0;
};

struct ForwardFlightConfig {
  model::DuctedFanParams params;
  model::BSplineSpec spline{6, 4, 4};  // paper: order 6, 4 intervals, 12 coefficients
  int num_breakpoints = 21;
  // Points between breakpoints where the input and z bounds hold too (a minimum-time plan
  // rides its bounds; 0 left 0.2 N excesses between breakpoints).
  int intermediate_points = 2;
  // T of a cold guess: at least horizon_guess_s, and the velocity change at
  // guess_acceleration_mps2.
  double horizon_guess_s = 3.0;
  double guess_acceleration_mps2 = 1.5;
  // T >= this: from steady flight at the command the minimum time would be zero.
  double min_horizon_s = 1.0;
  double fxb_min_n = 0.0;
  double fxb_max_n = 9.0;   // paper: F_Xb^max = 9 N
  double fzb_min_n = -3.0;  // ASSUMPTION: the thrust-vectoring limit (examples/min_time.hpp)
  double fzb_max_n = 3.0;
  double max_velocity_mps = 6.0;     // |v| accepted; the paper's schedule covers 0-6 m/s
  double max_z_excursion_m = 1.0;    // the stand's 2 m vertical travel about z_c
  // x''(0), z''(0) from the previous plan's input. Off: with it, 5-7 of the 30 solves of
  // a 60 s stick profile failed (forward_flight_test.cpp), none without.
  bool tie_initial_input = false;
  // Weight w [1/(N^2 s)] of the integrated 1/2 w |u - u_v|^2 added to T (u_v: the steady
  // flight's input). 0: the pure minimum-time problem.
  double input_weight = 0.1;
  ntg::NtgOptions solver;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
  /// Empty when `command` can be flown, else the reason.
  std::string ValidateCommand(const ForwardFlightCommand& command) const;
};

/// One minimum-time solve per call. Under an unchanged command, with the vehicle near where
/// the previous plan has it, the rest of that plan is the initial guess (the paper's warm
/// start); otherwise a cold guess (a blend from the state to the steady flight). Never
/// throws in Solve().
class ForwardFlightMpc {
 public:
  /// Throws std::invalid_argument("ForwardFlightMpc(): ...") on a bad config.
  explicit ForwardFlightMpc(const ForwardFlightConfig& config);

  /// From estimate x0 at t_s toward `command`; u_prev: the previous plan's input at t_s
  /// (used when tie_initial_input). The solution's trajectory is in world coordinates over
  /// [0, T], T = its horizon.
  PlannerSolution Solve(double t_s, const model::StateVector& x0, const model::InputVector& u_prev,
                        const ForwardFlightCommand& command);
  /// The next Solve() starts from the cold guess.
  void Reset() { has_previous_ = false; }

  const ForwardFlightConfig& config() const { return config_; }

 private:
  void ColdGuess(const model::StateVector& x0, const ForwardFlightCommand& command, double theta_end);
  void ShiftedGuess(double dt_s, const model::StateVector& x0, const ForwardFlightCommand& command);
  /// x0 is near where the previous plan is dt_s after its start (its rest is a good guess).
  bool OnPreviousPlan(double dt_s, const model::StateVector& x0) const;

  ForwardFlightConfig config_;
  std::shared_ptr<ForwardFlightCommand> command_ = std::make_shared<ForwardFlightCommand>();
  std::shared_ptr<Eigen::Vector2d> end_input_ = std::make_shared<Eigen::Vector2d>(Eigen::Vector2d::Zero());
  std::unique_ptr<ntg::NtgSolver> solver_;
  bool has_previous_ = false;
  ForwardFlightCommand previous_;  // of the previous solve
  double previous_t_s_ = 0.0;
  model::SplineTrajectory previous_plan_;  // world coordinates
};

}  // namespace harrier::planner
