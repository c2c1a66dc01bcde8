#pragma once
// `sim` plant backend: the ducted fan of paper eq. (20) (model::DuctedFan) with
// first-order actuators, a constant disturbance and the tethered stand's vertical travel,
// integrated by RK4 at integration_rate_hz, measured like the testbed's optical encoders.
//
//   plant state s = (q, u_a) in R^8: q = (x, z, theta, x', z', theta'), z down;
//                   u_a = actuator output (F_Xb, F_Zb) [N]
//   q'   = f(q, u_a) + (0, 0, 0, Fx_d / m, Fz_d / m, M_d / J)     (f: eq. 20)
//   u_a' = (sat(u_c) - u_a) / tau,   sat = clamp to [u_min, u_max]
//   stand: z is kept in [z_min_m, z_max_m]; hitting an end stops vertical motion
//          (inelastic: z' set to zero if moving further out)
//   y = quantize(q_{x,z,theta} + n),  n ~ N(0, diag(s_p^2, s_p^2, s_theta^2)),
//   quantize(v) = step * round(v / step) (step 0: none)
#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>

#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"

namespace harrier::io_bridge {

struct SimConfig {
  model::DuctedFanParams fan;
  double integration_rate_hz = 1000.0;
  // Actuator limits [N]: F_Xb (thrust, non-negative) and F_Zb (vectoring).
  model::InputVector u_min = model::InputVector(0.0, -4.0);
  model::InputVector u_max = model::InputVector(12.0, 4.0);
  double actuator_tau_s = 0.02;  // first-order lag of both actuators
  // Encoder-like measurement: gaussian noise, then quantisation.
  double position_noise_sigma_m = 1e-3;
  double theta_noise_sigma_rad = 1e-3;
  double position_quantum_m = 0.5e-3;
  double theta_quantum_rad = 2.0 * model::kPi / 8192.0;
  std::uint64_t seed = 1;
  // Initial plant state; the actuators start at the hover input (clamped).
  model::StateVector initial_state = model::DuctedFan::HoverState(0.0, 0.0);
  // Constant disturbance (Fx [N], Fz [N], M [N m]), world frame, z down.
  Eigen::Vector3d disturbance = Eigen::Vector3d::Zero();
  // Vertical travel of the 2 m stand, z down [m]: hover at mid-height by default.
  double z_min_m = -1.0;
  double z_max_m = 1.0;
  // A payload picked up in flight, unknown to the controller: from payload_at_s [s] of
  // simulated time on, mass and effective weight are (1 + payload_fraction) times the
  // model's. payload_at_s < 0: none.
  double payload_at_s = -1.0;
  double payload_fraction = 0.0;

  /// Empty when valid, else "field = value: rule" for the first bad field.
  std::string Validate() const;
};

class Simulator {
 public:
  /// Throws std::invalid_argument("Simulator(): ...") when config.Validate() fails.
  explicit Simulator(const SimConfig& config);

  /// Sets the actuator command, clamped to [u_min, u_max]. A non-finite command is
  /// refused: returns false and the previous command stays.
  bool SetCommand(const model::InputVector& u);

  /// Advances the plant by dt_s in RK4 steps of at most 1 / integration_rate_hz.
  /// Returns false (nothing happens) if dt_s is negative or not finite.
  bool Step(double dt_s);

  /// Noisy, quantised (x, z, theta); deterministic given the seed and call sequence.
  model::PositionVector Measure();

  const model::StateVector& truth() const { return q_; }
  const model::InputVector& applied() const { return u_a_; }  // actuator output
  const model::InputVector& command() const { return u_c_; }  // clamped command
  double time_s() const { return t_s_; }
  const model::DuctedFan& model() const { return model_; }
  bool payload_on() const { return payload_on_; }

 private:
  using PlantVector = Eigen::Matrix<double, model::kStateDim + model::kInputDim, 1>;
  PlantVector PlantDerivative(const PlantVector& s) const;
  void Rk4(double h_s);
  void ApplyStand();

  SimConfig config_;
  model::DuctedFan model_;
  bool payload_on_ = false;
  model::StateVector q_;
  model::InputVector u_a_;
  model::InputVector u_c_;
  double t_s_ = 0.0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace harrier::io_bridge
