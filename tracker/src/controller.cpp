#include "harrier/tracker/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "harrier/model/angle.hpp"
#include "harrier/model/lqr.hpp"
#include "harrier/model/steady_flight.hpp"

namespace harrier::tracker {
namespace {

using model::kPi;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

std::string Bad(const std::string& field, double value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

// Wraps to (-pi, pi].
double WrapAngle(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

const TrackerConfig& Validated(const TrackerConfig& config) {
  const std::string error = config.Validate();
  if (!error.empty()) throw std::invalid_argument("TwoDofController(): " + error);
  return config;
}

// LQR gains at every grid point, each closed loop checked (see ForwardFlightGainsConfig).
GainGrid MakeForwardFlightGrid(const model::DuctedFan& fan, const ForwardFlightGainsConfig& c) {
  GainGrid g;
  g.theta_min = c.theta_min_rad;
  g.theta_max = c.theta_max_rad;
  g.theta_points = c.theta_points;
  g.velocity_min = c.velocity_min_mps;
  g.velocity_max = c.velocity_max_mps;
  g.velocity_points = c.velocity_points;
  g.worst_closed_loop_real = -kInfinity;
  const Eigen::MatrixXd R = c.r_diag.asDiagonal();
  for (int i = 0; i < c.theta_points; ++i) {
    const double theta = c.theta_points == 1 ? c.theta_min_rad
        : c.theta_min_rad + (c.theta_max_rad - c.theta_min_rad) * i / (c.theta_points - 1);
    for (int j = 0; j < c.velocity_points; ++j) {
      const double v = c.velocity_points == 1 ? c.velocity_min_mps
          : c.velocity_min_mps + (c.velocity_max_mps - c.velocity_min_mps) * j / (c.velocity_points - 1);
      model::StateVector q = model::StateVector::Zero();
      q(model::kTheta) = theta;
      q(model::kXDot) = v;
      const model::Linearization lin =
          fan.Linearize(q, model::TranslationalBalanceInput(fan.params(), q));
      model::StateVector q_diag = c.q_diag;
      q_diag(model::kZ) += c.z_weight_per_mps * std::abs(v);
      const Eigen::MatrixXd Q = q_diag.asDiagonal();
      const model::CareResult care = model::SolveCare(lin.A, lin.B, Q, R);
      std::ostringstream at;
      at << "forward flight gains at theta = " << theta << " rad, x' = " << v << " m/s: ";
      if (!care.ok) throw std::runtime_error("TwoDofController(): " + at.str() + care.message);
      const model::StateMatrix closed = lin.A - lin.B * care.K;
      const double real = Eigen::EigenSolver<model::StateMatrix>(closed, false).eigenvalues().real().maxCoeff();
      if (!(real < 0.0)) {
        throw std::runtime_error("TwoDofController(): " + at.str() + "closed loop not stable (Re " +
                                 std::to_string(real) + ")");
      }
      g.worst_closed_loop_real = std::max(g.worst_closed_loop_real, real);
      g.gains.push_back(care.K);
    }
  }
  return g;
}

}  // namespace

GainMatrix GainGrid::At(double theta, double velocity) const {
  auto locate = [](double value, double lo, double hi, int n, int* k, double* w) {
    if (n == 1 || !(hi > lo)) {
      *k = 0;
      *w = 0.0;
      return;
    }
    const double s = std::clamp((value - lo) / (hi - lo), 0.0, 1.0) * (n - 1);
    *k = std::min(static_cast<int>(s), n - 2);
    *w = s - *k;
  };
  int i = 0, j = 0;
  double wi = 0.0, wj = 0.0;
  locate(theta, theta_min, theta_max, theta_points, &i, &wi);
  locate(velocity, velocity_min, velocity_max, velocity_points, &j, &wj);
  auto K = [&](int a, int b) -> const GainMatrix& {
    return gains[static_cast<std::size_t>(std::min(a, theta_points - 1) * velocity_points +
                                          std::min(b, velocity_points - 1))];
  };
  return (1 - wi) * ((1 - wj) * K(i, j) + wj * K(i, j + 1)) +
         wi * ((1 - wj) * K(i + 1, j) + wj * K(i + 1, j + 1));
}

std::string ForwardFlightGainsConfig::Validate() const {
  if (!enabled) return {};
  for (int i = 0; i < model::kStateDim; ++i) {
    if (!std::isfinite(q_diag(i)) || q_diag(i) < 0.0)
      return Bad("forward_flight.q_diag[" + std::to_string(i) + "]", q_diag(i), "must be finite and >= 0");
  }
  for (int i = 0; i < model::kInputDim; ++i) {
    if (!std::isfinite(r_diag(i)) || !(r_diag(i) > 0.0))
      return Bad("forward_flight.r_diag[" + std::to_string(i) + "]", r_diag(i), "must be finite and > 0");
  }
  if (!std::isfinite(z_weight_per_mps) || z_weight_per_mps < 0.0)
    return Bad("forward_flight.z_weight_per_mps", z_weight_per_mps, "must be finite and >= 0");
  if (!std::isfinite(theta_min_rad) || !std::isfinite(theta_max_rad) || !(theta_max_rad >= theta_min_rad))
    return Bad("forward_flight.theta_max_rad", theta_max_rad, "must be finite and >= theta_min_rad");
  if (!std::isfinite(velocity_min_mps) || !std::isfinite(velocity_max_mps) ||
      !(velocity_max_mps >= velocity_min_mps))
    return Bad("forward_flight.velocity_max_mps", velocity_max_mps, "must be finite and >= velocity_min_mps");
  if (theta_points < 1 || theta_points > 101)
    return Bad("forward_flight.theta_points", theta_points, "must be in [1, 101]");
  if (velocity_points < 1 || velocity_points > 101)
    return Bad("forward_flight.velocity_points", velocity_points, "must be in [1, 101]");
  return {};
}

std::string TrackerConfig::Validate() const {
  for (int i = 0; i < model::kStateDim; ++i) {
    if (!std::isfinite(q_diag(i)) || q_diag(i) < 0.0)
      return Bad("q_diag[" + std::to_string(i) + "]", q_diag(i), "must be finite and >= 0");
  }
  for (int i = 0; i < model::kInputDim; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!std::isfinite(r_diag(i)) || !(r_diag(i) > 0.0))
      return Bad("r_diag" + idx, r_diag(i), "must be finite and > 0");
    if (!std::isfinite(u_min(i))) return Bad("u_min" + idx, u_min(i), "must be finite");
    if (!std::isfinite(u_max(i)) || !(u_max(i) > u_min(i)))
      return Bad("u_max" + idx, u_max(i), "must be finite and > u_min");
  }
  if (!std::isfinite(gain_schedule_span_rad) || gain_schedule_span_rad < 0.0 ||
      gain_schedule_span_rad > 1.5)
    return Bad("gain_schedule_span_rad", gain_schedule_span_rad, "must be in [0, 1.5]");
  if (gain_schedule_points < 1 || gain_schedule_points > 1001)
    return Bad("gain_schedule_points", gain_schedule_points, "must be in [1, 1001]");
  if (!std::isfinite(theta_kp_n_per_rad) || theta_kp_n_per_rad < 0.0)
    return Bad("theta_kp_n_per_rad", theta_kp_n_per_rad, "must be finite and >= 0");
  if (!std::isfinite(theta_kd_n_s_per_rad) || theta_kd_n_s_per_rad < 0.0)
    return Bad("theta_kd_n_s_per_rad", theta_kd_n_s_per_rad, "must be finite and >= 0");
  return forward_flight.Validate();
}

TwoDofController::TwoDofController(const model::DuctedFan& model, const TrackerConfig& config)
    : model_(model), config_(Validated(config)) {
  const model::InputVector u_hover = model_.HoverInput();
  if ((u_hover.array() < config_.u_min.array()).any() ||
      (u_hover.array() > config_.u_max.array()).any()) {
    std::ostringstream os;
    os << "TwoDofController(): hover input (" << u_hover.transpose()
       << ") [N] outside [u_min, u_max]: the vehicle cannot hover";
    throw std::invalid_argument(os.str());
  }
  const model::Linearization lin =
      model_.Linearize(model::DuctedFan::HoverState(0.0, 0.0), u_hover);
  const Eigen::MatrixXd Q = config_.q_diag.asDiagonal();
  const Eigen::MatrixXd R = config_.r_diag.asDiagonal();
  const model::CareResult care = model::SolveCare(lin.A, lin.B, Q, R);
  if (!care.ok) {
    std::ostringstream os;
    os << "TwoDofController(): hover LQR failed (residual " << care.residual
       << "): " << care.message;
    throw std::runtime_error(os.str());
  }
  hover_gain_ = care.K;
  hover_riccati_ = care.P;
  // Schedule points: where the CARE fails (it should not near hover) the hover gain stands.
  const int n = config_.gain_schedule_points;
  schedule_.assign(static_cast<std::size_t>(n), hover_gain_);
  if (n > 1) {
    for (int k = 0; k < n; ++k) {
      const double theta = kPi / 2 + config_.gain_schedule_span_rad * (2.0 * k / (n - 1) - 1.0);
      model::StateVector q = model::DuctedFan::HoverState(0.0, 0.0);
      q(model::kTheta) = theta;
      const model::Linearization l = model_.Linearize(q, u_hover);
      const model::CareResult c = model::SolveCare(l.A, l.B, Q, R);
      if (c.ok) schedule_[static_cast<std::size_t>(k)] = c.K;
    }
  }
  if (config_.forward_flight.enabled) forward_gains_ = MakeForwardFlightGrid(model_, config_.forward_flight);
}

Reference TwoDofController::HoverReference(double x_m, double z_m) const {
  return Reference{model::DuctedFan::HoverState(x_m, z_m), model_.HoverInput()};
}

GainMatrix TwoDofController::Gain(const Reference& ref) const {
  if (ref.forward_flight && !forward_gains_.gains.empty() && std::isfinite(ref.x_d(model::kTheta)) &&
      std::isfinite(ref.x_d(model::kXDot))) {
    return forward_gains_.At(ref.x_d(model::kTheta), ref.x_d(model::kXDot));
  }
  const int n = config_.gain_schedule_points;
  if (n == 1 || !std::isfinite(ref.x_d(model::kTheta)) || config_.gain_schedule_span_rad == 0.0) {
    return hover_gain_;
  }
  const double offset = WrapAngle(ref.x_d(model::kTheta) - kPi / 2);
  const double s = std::clamp((offset / config_.gain_schedule_span_rad + 1.0) * 0.5, 0.0, 1.0) *
                   static_cast<double>(n - 1);
  const int k = std::min(static_cast<int>(s), n - 2);
  const double w = s - k;
  return (1.0 - w) * schedule_[static_cast<std::size_t>(k)] +
         w * schedule_[static_cast<std::size_t>(k + 1)];
}

model::InputVector TwoDofController::Compute(const model::StateVector& x_hat,
                                             const Reference& ref,
                                             double fxb_correction_n) const {
  model::InputVector u;
  if (!ref.u_d.allFinite()) {
    u = model_.HoverInput();
  } else if (!x_hat.allFinite() || !ref.x_d.allFinite()) {
    u = ref.u_d;  // feedforward only: no trustworthy error to feed back
  } else {
    model::StateVector error = ref.x_d - x_hat;
    error(model::kTheta) = WrapAngle(error(model::kTheta));
    u = ref.u_d + Gain(ref) * error;
    if (std::isfinite(fxb_correction_n)) u(model::kU0) += fxb_correction_n;
    if (ref.inner_loop) {
      u(model::kU1) += config_.theta_kp_n_per_rad * error(model::kTheta) +
                       config_.theta_kd_n_s_per_rad * error(model::kThetaDot);
    }
  }
  return u.cwiseMax(config_.u_min).cwiseMin(config_.u_max);
}

}  // namespace harrier::tracker
