#pragma once
// io_bridge's last line of defence: a hover hold flown on the plant's own measurements,
// independent of every other process.
//
// A local EKF (estimator::Ekf, the model of paper eq. 20) fuses every measurement io_bridge
// takes, with the command the plant is given as its input, so that it is converged when
// it is needed. Engage() starts a braking reference from the estimate (position p0,
// velocity v0, per axis x and z) and Command() flies the hover LQR along it:
//
//   reference, per axis (x and z), from the estimate's p0, v0 and the acceleration a0 the
//     model gives it under the input in force: the acceleration moves linearly from a0 to a
//     braking a1 over ramp_in, holds a1, and returns linearly to 0 over ramp_out, where
//     the velocity reaches 0 (|a1| <= brake_deceleration; less when that is enough). So
//     the attitude reference starts at the attitude the vehicle flies and ends upright;
//     each ramp lasts at least brake_ramp_s, longer when the attitude it turns through
//     would exceed max_pitch_rate (both axes share the ramps). Position
//     p_r, velocity v_r and acceleration a_r are the profile's exact integrals; afterwards
//     p_r holds where it stopped.
//   (z_r kept z_margin_m inside the stand's travel), and the attitude and thrust that give
//   (a_rx, a_rz) by eq. (20) without aerodynamics and F_Zb:
//     theta_r = atan2(m g_eff - m a_rz, m a_rx),  F_Xb,r = |(m a_rx, m g_eff - m a_rz)|
//   u = sat( u_r + K e ),  e = q_r - q_hat,  e_x, e_z clamped to +-max_position_error_m,
//   e_theta wrapped to (-pi, pi],  K = R^-1 B' P  (paper eq. 8-9, the linearisation at
//   hover),  sat = clamp to [u_min, u_max].
//
// So a vehicle moving when the commands stopped brakes at a deceleration its pitch can
// give (0.9 m/s^2 tilts it 26 deg; an LQR on the bare hover point asked 70-85 deg of
// pitch to stop 2 m/s) and hovers where it stopped. The estimate is usable while a
// measurement was fused within measurement_timeout_s; past that Command() returns nothing
// and the caller applies its open-loop safe command (the measurements themselves are
// gone). Not thread safe; never throws after construction.
#include <algorithm>
#include <optional>
#include <string>

#include "harrier/estimator/ekf.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::io_bridge {

struct HoverHoldConfig {
  model::DuctedFanParams fan;
  // LQR weights on (x, z, theta, x', z', theta') and (F_Xb, F_Zb): the paper's eq. (21)
  // with 10 times its pitch-rate weight, which held the pitch overshoot of a hold engaged
  // at 3 m/s to 1 deg past the braking attitude (4 deg with the paper's 0.3).
  model::StateVector q_diag = (model::StateVector() << 4.0, 15.0, 4.0, 1.0, 3.0, 3.0).finished();
  model::InputVector r_diag = model::InputVector(0.5, 0.5);
  // Actuator limits [N].
  model::InputVector u_min = model::InputVector(0.0, -4.0);
  model::InputVector u_max = model::InputVector(12.0, 4.0);
  double max_position_error_m = 0.3;     // clamp of e_x and e_z [m]
  double brake_deceleration_mps2 = 0.9;  // of the braking reference, per axis [m/s^2]
  double brake_ramp_s = 0.3;             // its shortest ramp [s]
  double max_pitch_rate_rad_s = 1.0;     // of the attitude reference, over a ramp
  // The stand's vertical travel [m] (z down) and how far inside it the hold point stays.
  double z_min_m = -1.0;
  double z_max_m = 1.0;
  double z_margin_m = 0.2;
  // No measurement fused for this long: the estimate is not used [s].
  double measurement_timeout_s = 0.3;
  estimator::EkfConfig ekf;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

class HoverHold {
 public:
  /// Throws std::invalid_argument("HoverHold(): config.field = value: rule"), or
  /// std::runtime_error when the Riccati equation at hover has no stabilising solution.
  explicit HoverHold(const HoverHoldConfig& config);

  /// The input the plant is given from t_s on (the EKF's input).
  void SetInput(const model::InputVector& u);
  /// A measurement of (x, z, theta) taken at t_s [s, plant time]. Returns the EKF's verdict;
  /// one whose z lies beyond the stand's travel by more than 0.1 m is a glitch, refused
  /// (kRejectedGate) before the EKF sees it.
  estimator::MeasurementStatus OnMeasurement(double t_s, const model::PositionVector& y);

  /// Whether the estimate may be flown at t_s.
  bool Usable(double t_s) const;
  /// Starts the braking reference from the estimate (predicted to t_s). False, nothing
  /// changed, when the estimate is not usable.
  bool Engage(double t_s);
  /// The hold law at t_s; nullopt when the estimate is not usable or Engage() never
  /// succeeded.
  std::optional<model::InputVector> Command(double t_s);

  /// The reference state and input at t_s (after Engage()).
  struct Reference {
    model::StateVector state;
    model::InputVector input;
    double ax_mps2 = 0.0, az_mps2 = 0.0;  // the profile's acceleration
  };
  Reference ReferenceAt(double t_s) const;

  /// Where the engaged hold comes to rest (x, z) [m].
  double hold_x_m() const { return x_.stop; }
  double hold_z_m() const { return std::clamp(z_.stop, z_lo_, z_hi_); }
  const model::StateVector& estimate() const { return ekf_.state(); }
  const estimator::EkfStats& stats() const { return ekf_.stats(); }
  const Eigen::Matrix<double, model::kInputDim, model::kStateDim>& gain() const { return K_; }

 private:
  HoverHoldConfig config_;
  model::DuctedFan fan_;
  estimator::Ekf ekf_;
  Eigen::Matrix<double, model::kInputDim, model::kStateDim> K_;
  model::InputVector hover_input_;
  double last_fused_t_s_ = 0.0;
  bool fused_any_ = false;
  bool engaged_ = false;
  double engaged_t_s_ = 0.0;
  // One axis of the braking reference (see the header comment).
  struct Brake {
    double p0 = 0.0, v0 = 0.0, a0 = 0.0;
    double a1 = 0.0;          // the braking acceleration held [m/s^2]
    double ramp_in_s = 0.0;   // a0 -> a1
    double hold_s = 0.0;      // at a1
    double ramp_out_s = 0.0;  // a1 -> 0
    double stop = 0.0;    // where it comes to rest
    // (p, v, a) of the reference tau after the engagement.
    void At(double tau, double* p, double* v, double* a) const;
  };
  Brake MakeBrake(double p0, double v0, double a0, double ramp_in_s, double ramp_out_s) const;
  /// The reference attitude and thrust that give accelerations (a_x, a_z).
  double Attitude(double a_x, double a_z, double* thrust_n) const;
  Brake x_, z_;
  double z_lo_ = 0.0, z_hi_ = 0.0;  // the hold's z range (the stand's, less the margin)
};

}  // namespace harrier::io_bridge
