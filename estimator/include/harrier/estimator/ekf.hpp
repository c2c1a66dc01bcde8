#pragma once
// Extended Kalman filter on the ducted fan model, paper eq. (20).
//
//   state  q = (x, z, theta, x', z', theta')      [m, m, rad, m/s, m/s, rad/s], z down
//   input  u = (F_Xb, F_Zb) [N]: the applied command, clamped to [u_min, u_max] and held
//   measurement y = (x, z, theta) + v,  v ~ N(0, R),  R = diag(s_p^2, s_p^2, s_theta^2)
//
// Prediction (continuous white acceleration noise of spectral density q_lin, q_ang):
//   q+ = RK4(f, q, u, dt),  P+ = Phi P Phi' + Qd,  Phi = I + A dt + A^2 dt^2 / 2,
//   A = df/dq (model::DuctedFan::Linearize),  Qd the exact white-acceleration-noise
//   discretisation per axis, q * [dt^3/3, dt^2/2; dt^2/2, dt],
// sub-stepped at max_prediction_step_s. Update: innovation nu = y - H q (theta wrapped to
// (-pi, pi]), S = H P H' + R, NIS = nu' S^-1 nu; the sample is fused only if
// NIS <= gate_chi2 (Mahalanobis gate), with the Joseph-form covariance update.
#include <cstdint>
#include <string>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::estimator {

struct EkfConfig {
  // Measurement noise (1 sigma).
  double position_sigma_m = 1.5e-3;
  double theta_sigma_rad = 1.5e-3;
  // Process noise spectral densities of the unmodelled accelerations (actuator lag,
  // aerodynamic and stand-friction mismatch). Sized for the 20 ms actuator lag of the sim:
  // a 6 N/s command slew leaves ~0.05 m/s^2 and ~0.5 rad/s^2 unmodelled for ~0.5 s.
  double linear_accel_psd_m2_s3 = 0.05;    // [(m/s^2)^2 / Hz]
  double angular_accel_psd_rad2_s3 = 1.0;  // [(rad/s^2)^2 / Hz]
  // Initial uncertainty; Initialize() sets the velocities to zero.
  double initial_position_sigma_m = 0.01;
  double initial_theta_sigma_rad = 0.01;
  double initial_velocity_sigma_m_s = 0.5;
  double initial_rate_sigma_rad_s = 1.0;
  // Chi-square gate on the NIS, 3 dof: 16.27 = 99.9 %.
  double gate_chi2 = 16.27;
  // After this many consecutive gate rejections the filter is taken as diverged (e.g. a
  // saturated, spinning vehicle far outside the process-noise model) and re-initialised
  // from the next measurement, with the velocity differenced from the last rejected one;
  // without this a lost filter would gate out every sample.
  // 0 disables the reset. 20 = 0.1 s at 200 Hz.
  int max_consecutive_rejections = 20;
  // Longest single prediction step [s]; longer spans are sub-stepped.
  double max_prediction_step_s = 0.005;
  // A measurement more than this after the filter time re-initialises the filter from
  // it instead of predicting blind over the gap [s].
  double max_gap_s = 1.0;
  // Input limits the held command is clamped to (the actuator limits) [N].
  model::InputVector u_min = model::InputVector(0.0, -4.0);
  model::InputVector u_max = model::InputVector(12.0, 4.0);

  /// Empty when valid, else "field = value: rule" for the first bad field.
  std::string Validate() const;
};

enum class MeasurementStatus {
  kFused,              // innovation passed the gate and was fused
  kInitialized,        // first measurement (or one after a gap > max_gap_s): filter reset
  kRejectedNonFinite,  // NaN / inf in the measurement or its time
  kRejectedGate,       // NIS > gate_chi2; the prediction is kept
  kRejectedStale,      // timestamp older than the filter time; nothing changes
};

/// Returns a short name ("fused", "rejected_gate", ...) for logs.
const char* ToString(MeasurementStatus status);

struct EkfStats {
  std::uint64_t fused = 0;
  std::uint64_t initialized = 0;  // (re)initialisations by Update(), not Initialize() calls
  std::uint64_t rejected_non_finite = 0;
  std::uint64_t rejected_gate = 0;
  std::uint64_t rejected_stale = 0;
};

class Ekf {
 public:
  /// Throws std::invalid_argument("Ekf(): ...") when config.Validate() fails.
  Ekf(const model::DuctedFan& model, const EkfConfig& config);

  /// Resets the filter to position z at time t_s, velocities zero, covariance from config.
  /// Returns false (and changes nothing) if z or t_s is not finite.
  bool Initialize(const model::PositionVector& z, double t_s);
  bool initialized() const { return initialized_; }

  /// Holds u (clamped to [u_min, u_max]) from the filter time on. A non-finite u is
  /// ignored (the previous input is kept) and false returned. Initially the hover input.
  bool SetInput(const model::InputVector& u);
  const model::InputVector& input() const { return u_; }

  /// Predicts to t_s and fuses z if it passes the gate. An uninitialised filter is
  /// initialised from the first finite measurement. Never throws.
  MeasurementStatus Update(double t_s, const model::PositionVector& z);

  /// Prediction only (e.g. to publish the state between measurements). Returns false,
  /// changing nothing, if not initialised, t_s is not finite or t_s < time().
  bool PredictTo(double t_s);

  /// The model the prediction uses from now on (an online customization of its
  /// parameters); the state and covariance carry over.
  void SetModel(const model::DuctedFan& model) { model_ = model; }
  const model::DuctedFan& model() const { return model_; }

  const model::StateVector& state() const { return x_; }
  const model::StateMatrix& covariance() const { return P_; }
  double time() const { return t_s_; }
  const EkfStats& stats() const { return stats_; }
  /// Normalised innovation squared of the last gated measurement (fused or not).
  double last_nis() const { return last_nis_; }

 private:
  void PredictStep(double dt_s);

  model::DuctedFan model_;
  EkfConfig config_;
  Eigen::Matrix3d R_;
  bool initialized_ = false;
  double t_s_ = 0.0;
  model::StateVector x_ = model::StateVector::Zero();
  model::StateMatrix P_ = model::StateMatrix::Identity();
  model::InputVector u_;
  EkfStats stats_;
  double last_nis_ = 0.0;
  int consecutive_rejections_ = 0;
  model::PositionVector last_rejected_z_ = model::PositionVector::Zero();
  double last_rejected_t_s_ = 0.0;
};

}  // namespace harrier::estimator
