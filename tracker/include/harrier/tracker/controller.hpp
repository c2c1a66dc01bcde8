#pragma once
// Two-degree-of-freedom tracking law (paper sec. 1 and Fig. 1):
//
//   u = sat( u_d + K (x_d - x_hat) ),   sat = clamp to [u_min, u_max]
//
// (x_d, u_d) is a feasible reference of the ducted fan model (eq. 20), from the planner or
// the hover equilibrium; the theta component of x_d - x_hat is wrapped to (-pi, pi].
// K = R^-1 B' P is the LQR gain of eq. (8)-(9) for the Jacobian linearisation (A, B) at
// hover with the paper's sec. 5.3 weights Q = diag{4, 15, 4, 1, 3, 0.3}, R = diag{0.5, 0.5}.
// Gain(ref) is the one place the gain is chosen: a schedule K(theta_d), LQR gains of the
// linearisation at pitch theta_d (hover thrust, rest), interpolated linearly in theta_d
// over +-gain_schedule_span_rad about hover and held beyond it. With a trajectory
// reference (ref.inner_loop) an inner PD loop on (theta, theta') toward the reference's
// (theta_d, theta_d') adds to F_Zb, the paper's sec. 5.3 inner loop:
//   F_Zb += kp (theta_d - theta) + kd (theta_d' - theta').
#include <Eigen/Core>
#include <string>
#include <vector>

#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::tracker {

using GainMatrix = Eigen::Matrix<double, model::kInputDim, model::kStateDim>;

/// The forward flight mode's gains (paper sec. 5.2): LQR gains on a grid of operating points
/// over pitch theta and forward velocity x', interpolated bilinearly in (theta_d, x'_d) and
/// held beyond the grid. Each point linearises eq. (20) at (theta, x', z' = 0, theta' = 0)
/// with the input that holds x'' = z'' = 0 there (model/steady_flight.hpp). Less weight on
/// x than in hover, and the z weight scheduled on the speed: q_z(x') = q_z + z_weight_per_mps |x'|.
/// In our convention hover is theta = pi/2; the paper's range of pi about hover, [0, pi],
/// is narrowed by 0.3 rad at each end because at theta = 0 or pi at rest the linearisation
/// is not stabilisable (F_Zb alone drives z and theta: the CARE fails there). The steady
/// flights of |x'| <= 6 m/s lie in [0.96, 2.29] rad. x' spans both directions because the
/// operator also flies backwards.
struct ForwardFlightGainsConfig {
  bool enabled = false;
  model::StateVector q_diag = (model::StateVector() << 0.4, 15.0, 4.0, 1.0, 3.0, 0.3).finished();
  double z_weight_per_mps = 2.0;
  model::InputVector r_diag = model::InputVector(0.5, 0.5);
  double theta_min_rad = 0.3;
  double theta_max_rad = model::kPi - 0.3;
  int theta_points = 13;
  double velocity_min_mps = -6.0;
  double velocity_max_mps = 6.0;
  int velocity_points = 13;

  std::string Validate() const;
};

struct TrackerConfig {
  // Paper sec. 5.3, eq. (21).
  model::StateVector q_diag = (model::StateVector() << 4.0, 15.0, 4.0, 1.0, 3.0, 0.3).finished();
  model::InputVector r_diag = model::InputVector(0.5, 0.5);
  // Actuator limits [N] (same defaults as io_bridge::SimConfig).
  model::InputVector u_min = model::InputVector(0.0, -4.0);
  model::InputVector u_max = model::InputVector(12.0, 4.0);
  // Gain schedule over theta_d; 1 point: the hover gain only.
  double gain_schedule_span_rad = 0.8;
  int gain_schedule_points = 17;
  // Inner PD loop on theta (trajectory references only) [N/rad], [N s/rad].
  double theta_kp_n_per_rad = 0.0;
  double theta_kd_n_s_per_rad = 0.0;
  ForwardFlightGainsConfig forward_flight;

  /// Empty when valid, else "field = value: rule" for the first bad field.
  std::string Validate() const;
};

/// Reference state and feedforward input at one instant.
struct Reference {
  model::StateVector x_d;
  model::InputVector u_d;
  bool inner_loop = false;  // apply the inner theta PD loop (trajectory tracking)
  bool forward_flight = false;  // a forward flight plan: the (theta, x') schedule's gains
};

/// Gains on a grid over (theta, x'), row-major in theta.
struct GainGrid {
  double theta_min = 0.0, theta_max = 0.0;
  int theta_points = 1;
  double velocity_min = 0.0, velocity_max = 0.0;
  int velocity_points = 1;
  std::vector<GainMatrix> gains;
  double worst_closed_loop_real = 0.0;  // max Re(eig(A - B K)) over the grid points

  /// Bilinear in (theta, v), clamped to the grid.
  GainMatrix At(double theta, double velocity) const;
};

class TwoDofController {
 public:
  /// Linearises the model at hover and solves the CARE; with forward_flight.enabled also
  /// the forward flight grid, every point of which must give a stable closed loop. Throws
  /// std::invalid_argument ("TwoDofController(): ...") on a bad config and
  /// std::runtime_error with the CARE residual, or the grid point that is not stable.
  TwoDofController(const model::DuctedFan& model, const TrackerConfig& config);

  /// Hover equilibrium at (x, z): theta = pi/2, rates zero, u_d = (m g_eff, 0).
  Reference HoverReference(double x_m, double z_m) const;

  /// The saturated 2-DOF law. Never throws. fxb_correction_n (the altitude integral,
  /// altitude_integrator.hpp) adds to F_Xb with the feedback. Fallbacks (the documented
  /// safe commands): a non-finite ref.u_d gives the hover input; a non-finite x_hat or
  /// ref.x_d drops the feedback and the correction and gives sat(ref.u_d). Both are clamped
  /// to [u_min, u_max].
  model::InputVector Compute(const model::StateVector& x_hat, const Reference& ref,
                             double fxb_correction_n = 0.0) const;

  /// Feedback gain used for ref: the forward flight grid at (theta_d, x'_d) for a forward
  /// flight reference (when enabled), else the hover schedule at theta_d.
  GainMatrix Gain(const Reference& ref) const;
  /// The forward flight grid (empty gains when not enabled).
  const GainGrid& forward_flight_gains() const { return forward_gains_; }

  const GainMatrix& hover_gain() const { return hover_gain_; }
  /// Riccati solution at hover (also the CLF terminal cost matrix of eq. 21).
  const model::StateMatrix& hover_riccati() const { return hover_riccati_; }
  const TrackerConfig& config() const { return config_; }

 private:
  model::DuctedFan model_;
  TrackerConfig config_;
  GainMatrix hover_gain_;
  model::StateMatrix hover_riccati_;
  std::vector<GainMatrix> schedule_;  // gains at theta = pi/2 + span * (2k/(n-1) - 1)
  GainGrid forward_gains_;
};

}  // namespace harrier::tracker
