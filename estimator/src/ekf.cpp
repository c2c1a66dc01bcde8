#include "harrier/estimator/ekf.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "harrier/model/angle.hpp"
#include "harrier/model/integrator.hpp"

namespace harrier::estimator {
namespace {

using model::InputVector;
using model::PositionVector;
using model::StateMatrix;
using model::StateVector;

using model::kPi;

std::string Bad(const std::string& field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

// Wraps to (-pi, pi].
double WrapAngle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

const EkfConfig& Validated(const EkfConfig& config) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("Ekf(): " + error);
  return config;
}

}  // namespace

std::string EkfConfig::Validate() const {
  if (!Positive(position_sigma_m))
    return Bad("position_sigma_m", position_sigma_m, "must be finite and > 0");
  if (!Positive(theta_sigma_rad))
    return Bad("theta_sigma_rad", theta_sigma_rad, "must be finite and > 0");
  if (!Positive(linear_accel_psd_m2_s3))
    return Bad("linear_accel_psd_m2_s3", linear_accel_psd_m2_s3, "must be finite and > 0");
  if (!Positive(angular_accel_psd_rad2_s3))
    return Bad("angular_accel_psd_rad2_s3", angular_accel_psd_rad2_s3, "must be finite and > 0");
  if (!Positive(initial_position_sigma_m))
    return Bad("initial_position_sigma_m", initial_position_sigma_m, "must be finite and > 0");
  if (!Positive(initial_theta_sigma_rad))
    return Bad("initial_theta_sigma_rad", initial_theta_sigma_rad, "must be finite and > 0");
  if (!Positive(initial_velocity_sigma_m_s))
    return Bad("initial_velocity_sigma_m_s", initial_velocity_sigma_m_s, "must be finite and > 0");
  if (!Positive(initial_rate_sigma_rad_s))
    return Bad("initial_rate_sigma_rad_s", initial_rate_sigma_rad_s, "must be finite and > 0");
  if (!Positive(gate_chi2)) return Bad("gate_chi2", gate_chi2, "must be finite and > 0");
  if (!Positive(max_prediction_step_s) || max_prediction_step_s > 0.1)
    return Bad("max_prediction_step_s", max_prediction_step_s, "must be in (0, 0.1]");
  if (max_consecutive_rejections < 0)
    return Bad("max_consecutive_rejections", max_consecutive_rejections, "must be >= 0 (0: off)");
  if (!Positive(max_gap_s) || max_gap_s < max_prediction_step_s)
    return Bad("max_gap_s", max_gap_s, "must be finite and >= max_prediction_step_s");
  for (int i = 0; i < model::kInputDim; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!std::isfinite(u_min(i))) return Bad("u_min" + idx, u_min(i), "must be finite");
    if (!std::isfinite(u_max(i)) || !(u_max(i) > u_min(i)))
      return Bad("u_max" + idx, u_max(i), "must be finite and > u_min");
  }
  return {};
}

const char* ToString(MeasurementStatus status) {
  switch (status) {
    case MeasurementStatus::kFused:
      return "fused";
    case MeasurementStatus::kInitialized:
      return "initialized";
    case MeasurementStatus::kRejectedNonFinite:
      return "rejected_non_finite";
    case MeasurementStatus::kRejectedGate:
      return "rejected_gate";
    case MeasurementStatus::kRejectedStale:
      return "rejected_stale";
  }
  return "unknown";
}

Ekf::Ekf(const model::DuctedFan& model, const EkfConfig& config)
    : model_(model), config_(Validated(config)) {
  const double sp2 = config_.position_sigma_m * config_.position_sigma_m;
  const double st2 = config_.theta_sigma_rad * config_.theta_sigma_rad;
  R_ = Eigen::Vector3d(sp2, sp2, st2).asDiagonal();
  u_ = model_.HoverInput().cwiseMax(config_.u_min).cwiseMin(config_.u_max);
}

bool Ekf::Initialize(const PositionVector& z, double t_s) {
  if (!z.allFinite() || !std::isfinite(t_s)) return false;
  x_.setZero();
  x_.head<model::kPositionDim>() = z;
  x_(model::kTheta) = WrapAngle(z(2));
  StateVector sigma;
  sigma << config_.initial_position_sigma_m, config_.initial_position_sigma_m,
      config_.initial_theta_sigma_rad, config_.initial_velocity_sigma_m_s,
      config_.initial_velocity_sigma_m_s, config_.initial_rate_sigma_rad_s;
  P_ = sigma.cwiseAbs2().asDiagonal();
  t_s_ = t_s;
  initialized_ = true;
  return true;
}

bool Ekf::SetInput(const InputVector& u) {
  if (!u.allFinite()) return false;
  u_ = u.cwiseMax(config_.u_min).cwiseMin(config_.u_max);
  return true;
}

void Ekf::PredictStep(double dt_s) {
  // Covariance with the Jacobian at the start of the step (second-order Phi), mean by RK4.
  const StateMatrix A = model_.Linearize(x_, u_).A;
  const StateMatrix Phi = StateMatrix::Identity() + A * dt_s + 0.5 * (A * A) * (dt_s * dt_s);
  // White acceleration noise per axis: q [dt^3/3, dt^2/2; dt^2/2, dt] on (pos, vel).
  StateMatrix Qd = StateMatrix::Zero();
  const double dt2 = dt_s * dt_s;
  const double dt3 = dt2 * dt_s;
  const double psd[3] = {config_.linear_accel_psd_m2_s3, config_.linear_accel_psd_m2_s3,
                         config_.angular_accel_psd_rad2_s3};
  for (int i = 0; i < 3; ++i) {
    Qd(i, i) = psd[i] * dt3 / 3.0;
    Qd(i, i + 3) = Qd(i + 3, i) = psd[i] * dt2 / 2.0;
    Qd(i + 3, i + 3) = psd[i] * dt_s;
  }
  x_ = model::Rk4Step(model_, x_, u_, dt_s);
  x_(model::kTheta) = WrapAngle(x_(model::kTheta));
  P_ = Phi * P_ * Phi.transpose() + Qd;
  P_ = 0.5 * (P_ + P_.transpose());
}

bool Ekf::PredictTo(double t_s) {
  if (!initialized_ || !std::isfinite(t_s) || t_s < t_s_) return false;
  const double span = t_s - t_s_;
  if (span > 0.0) {
    const int n =
        std::max(1, static_cast<int>(std::ceil(span / config_.max_prediction_step_s - 1e-9)));
    const double h = span / n;
    for (int i = 0; i < n; ++i) PredictStep(h);
  }
  t_s_ = t_s;
  return true;
}

MeasurementStatus Ekf::Update(double t_s, const PositionVector& z) {
  if (!std::isfinite(t_s) || !z.allFinite()) {
    ++stats_.rejected_non_finite;
    return MeasurementStatus::kRejectedNonFinite;
  }
  const bool diverged = config_.max_consecutive_rejections > 0 &&
                        consecutive_rejections_ >= config_.max_consecutive_rejections;
  if (!initialized_ || t_s - t_s_ > config_.max_gap_s || (diverged && t_s >= t_s_)) {
    Initialize(z, t_s);
    const double dt = t_s - last_rejected_t_s_;
    if (diverged && dt > 0.0 && dt <= config_.max_gap_s) {
      // A lost filter is usually lost because the vehicle moves fast: start from the
      // differenced velocity rather than from rest (its error, ~sqrt(2) sigma / dt, is
      // within the initial velocity sigma at 200 Hz).
      Eigen::Vector3d diff = z - last_rejected_z_;
      diff(2) = WrapAngle(diff(2));
      x_.tail<3>() = diff / dt;
    }
    consecutive_rejections_ = 0;
    ++stats_.initialized;
    return MeasurementStatus::kInitialized;
  }
  if (t_s < t_s_) {
    ++stats_.rejected_stale;
    return MeasurementStatus::kRejectedStale;
  }
  PredictTo(t_s);

  // H = [I_3 0]: the innovation and its covariance are slices of the state.
  Eigen::Vector3d nu = z - x_.head<3>();
  nu(2) = WrapAngle(nu(2));
  const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + R_;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) {
    // Unreachable with R > 0 and P >= 0 unless P was corrupted: refuse to fuse.
    ++stats_.rejected_gate;
    return MeasurementStatus::kRejectedGate;
  }
  last_nis_ = nu.dot(llt.solve(nu));
  if (!(last_nis_ <= config_.gate_chi2)) {
    ++stats_.rejected_gate;
    ++consecutive_rejections_;
    last_rejected_z_ = z;
    last_rejected_t_s_ = t_s;
    return MeasurementStatus::kRejectedGate;
  }
  const Eigen::Matrix<double, 6, 3> PHt = P_.leftCols<3>();
  const Eigen::Matrix<double, 6, 3> K = llt.solve(PHt.transpose()).transpose();
  x_ += K * nu;
  x_(model::kTheta) = WrapAngle(x_(model::kTheta));
  // Joseph form (I - KH) P (I - KH)' + K R K' keeps P symmetric positive definite.
  StateMatrix IKH = StateMatrix::Identity();
  IKH.leftCols<3>() -= K;
  P_ = IKH * P_ * IKH.transpose() + K * R_ * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  consecutive_rejections_ = 0;
  ++stats_.fused;
  return MeasurementStatus::kFused;
}

}  // namespace harrier::estimator
