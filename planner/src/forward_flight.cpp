#include "harrier/planner/forward_flight.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "harrier/fan_problem/fan_problem.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/bspline.hpp"
#include "harrier/model/ducted_fan_flat.hpp"
#include "harrier/model/ducted_fan_trajectory.hpp"
#include "harrier/model/steady_flight.hpp"

namespace harrier::planner {
namespace {

namespace flat = model::flat;
using model::kPi;
constexpr int kX = flat::kOutputX, kZ = flat::kOutputZ, kTheta = flat::kOutputTheta;

template <typename V>
std::string Bad(const std::string& field, V value, const char* rule) {
  std::ostringstream os;
  os << field << " = " << value << ": " << rule;
  return os.str();
}

// sqrt(w) (u - u_v): the input's distance from the steady flight's, a small regularization
// of the minimum-time problem (whose optimum is otherwise bang-bang on the bounds, where
// the SQP's steps stall) that also keeps the plans smooth for the tracker.
struct InputCost {
  std::shared_ptr<fan_problem::FlatMapMemo> flat;
  std::shared_ptr<const Eigen::Vector2d> end_input;
  double sqrt_weight;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    T input[2];
    T phi;
    flat->InputsAndResidual(z, input, &phi);
    r[0] = sqrt_weight * (input[0] - (*end_input)(0));
    r[1] = sqrt_weight * (input[1] - (*end_input)(1));
    return true;
  }
};

// Final (x' - v, x''): x(T) is free, so these are rows rather than eliminated values. Reads
// the command at evaluation time so that one problem serves every command.
class FinalVelocityRows final : public ntg::PointFunction {
 public:
  explicit FinalVelocityRows(std::shared_ptr<const ForwardFlightCommand> command)
      : command_(std::move(command)) {}
  int NumValues() const override { return 2; }
  int NumFlat() const override { return model::kDuctedFanFlatDim; }
  uint64_t NonlinearFlatMask() const override { return 0; }
  bool Evaluate(const double* z, double /*horizon_s*/, double* values,
                double* jacobian) const override {
    values[0] = z[flat::kXDot] - command_->velocity_mps;
    values[1] = z[flat::kXDdot];
    if (jacobian != nullptr) {
      const int cols = model::kDuctedFanFlatDim + 1;
      std::fill(jacobian, jacobian + 2 * cols, 0.0);
      jacobian[flat::kXDot] = 1.0;
      jacobian[cols + flat::kXDdot] = 1.0;
    }
    return true;
  }

 private:
  std::shared_ptr<const ForwardFlightCommand> command_;
};

// T >= min_horizon_s: already in steady flight at the command, the minimum time would
// collapse to zero.
struct HorizonRow {
  template <typename T>
  bool operator()(const T* /*z*/, const T& horizon, T* g) const {
    g[0] = horizon;
    return true;
  }
};

const ForwardFlightConfig& Validated(const ForwardFlightConfig& c) {
  const std::string e = c.Validate();
  if (!e.empty()) throw std::invalid_argument("ForwardFlightMpc(): config." + e);
  return c;
}

ntg::OcpProblem MakeProblem(const ForwardFlightConfig& c,
                            std::shared_ptr<const ForwardFlightCommand> command,
                            std::shared_ptr<const Eigen::Vector2d> end_input) {
  ntg::OcpProblem p;
  p.outputs = fan_problem::Outputs(c.spline);
  p.num_breakpoints = c.num_breakpoints;
  p.intermediate_points = c.intermediate_points;
  p.horizon_s = c.horizon_guess_s;
  p.free_final_time = true;
  const std::size_t tie = c.tie_initial_input ? 3 : 2;
  p.initial_values = {std::vector<double>(tie, 0.0), std::vector<double>(tie, 0.0), {kPi / 2, 0.0}};
  p.final_values = {{}, {0.0, 0.0, 0.0}, {kPi / 2, 0.0}};
  p.final_cost = fan_problem::TimeCost();
  const auto flat_map = std::make_shared<fan_problem::FlatMapMemo>(c.params);
  if (c.input_weight > 0.0) {
    p.integrated_cost = ntg::MakeAutoDiffPointFunction<2, model::kDuctedFanFlatDim>(
        InputCost{flat_map, std::move(end_input), std::sqrt(c.input_weight)},
        model::kDuctedFanNonlinearFlat);
  }
  p.trajectory_constraints.push_back(fan_problem::DynamicsConstraint(flat_map));
  // The bounds hold between the breakpoints too when intermediate points are configured.
  p.trajectory_constraints.push_back(
      fan_problem::InputConstraint(flat_map, fan_problem::InputBoxOf(c), c.intermediate_points > 0));
  ntg::PointConstraint altitude = fan_problem::AltitudeExcursionConstraint(c.max_z_excursion_m);
  altitude.also_between = c.intermediate_points > 0;
  p.trajectory_constraints.push_back(std::move(altitude));
  ntg::PointConstraint final_velocity;
  final_velocity.function = std::make_unique<FinalVelocityRows>(std::move(command));
  final_velocity.lower = Eigen::Vector2d::Zero();
  final_velocity.upper = Eigen::Vector2d::Zero();
  p.final_constraints.push_back(std::move(final_velocity));
  ntg::PointConstraint horizon;
  horizon.function = ntg::MakeAutoDiffPointFunction<1, model::kDuctedFanFlatDim>(HorizonRow{}, 0);
  horizon.lower = Eigen::VectorXd::Constant(1, c.min_horizon_s);
  horizon.upper = Eigen::VectorXd::Constant(1, ntg::kInf);
  p.final_constraints.push_back(std::move(horizon));
  return p;
}

// Coefficients of f sampled at the Greville abscissae (a B-spline's coefficients lie close
// to its values there): a smooth guess without a fit.
template <typename F>
Eigen::VectorXd AtGreville(const model::BSplineSpec& spec, double horizon_s, F f) {
  const std::vector<double> knots = model::MakeClampedKnots(spec);
  const int n = spec.NumCoefficients();
  Eigen::VectorXd c(n);
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = 1; k < spec.order; ++k) s += knots[static_cast<std::size_t>(i + k)];
    c(i) = f(horizon_s * s / (spec.order - 1));
  }
  return c;
}

}  // namespace

std::string ForwardFlightConfig::Validate() const {
  std::string e = params.Validate();
  if (!e.empty()) return "params." + e;
  e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.NumCoefficients() < 7) return "spline: needs >= 7 coefficients (3 fixed at each end)";
  if (num_breakpoints < 2) return Bad("num_breakpoints", num_breakpoints, "must be >= 2");
  if (intermediate_points < 0) return Bad("intermediate_points", intermediate_points, "must be >= 0");
  if (!std::isfinite(min_horizon_s) || !(min_horizon_s > 0.0))
    return Bad("min_horizon_s", min_horizon_s, "must be finite and > 0");
  if (!std::isfinite(horizon_guess_s) || !(horizon_guess_s >= min_horizon_s))
    return Bad("horizon_guess_s", horizon_guess_s, "must be finite and >= min_horizon_s");
  if (!std::isfinite(guess_acceleration_mps2) || !(guess_acceleration_mps2 > 0.0))
    return Bad("guess_acceleration_mps2", guess_acceleration_mps2, "must be finite and > 0");
  if (!std::isfinite(fxb_min_n) || !std::isfinite(fxb_max_n) || !(fxb_min_n < fxb_max_n))
    return Bad("fxb_max_n", fxb_max_n, "must be finite and > fxb_min_n");
  if (!std::isfinite(fzb_min_n) || !std::isfinite(fzb_max_n) || !(fzb_min_n < fzb_max_n))
    return Bad("fzb_max_n", fzb_max_n, "must be finite and > fzb_min_n");
  if (!std::isfinite(max_velocity_mps) || !(max_velocity_mps > 0.0))
    return Bad("max_velocity_mps", max_velocity_mps, "must be finite and > 0");
  if (!std::isfinite(input_weight) || input_weight < 0.0)
    return Bad("input_weight", input_weight, "must be finite and >= 0");
  if (!(max_z_excursion_m > 0.0)) return Bad("max_z_excursion_m", max_z_excursion_m, "must be > 0");
  e = solver.Validate();
  if (!e.empty()) return "solver." + e;
  for (double v : {-max_velocity_mps, max_velocity_mps}) {
    if (!model::SolveSteadyFlight(params, v).ok)
      return Bad("max_velocity_mps", max_velocity_mps, "no steady flight at the limit");
  }
  return {};
}

std::string ForwardFlightConfig::ValidateCommand(const ForwardFlightCommand& c) const {
  if (!std::isfinite(c.velocity_mps) || std::abs(c.velocity_mps) > max_velocity_mps)
    return Bad("velocity_mps", c.velocity_mps, "must be finite with |v| <= max_velocity_mps");
  if (!std::isfinite(c.z_m)) return Bad("z_m", c.z_m, "must be finite");
  // The plan ends in this steady flight: its input must lie inside the bounds (a damaged
  // actuator may leave only some speeds flyable).
  const model::SteadyFlight s = model::SolveSteadyFlight(params, c.velocity_mps);
  if (!s.ok) return "velocity_mps = " + std::to_string(c.velocity_mps) + ": " + s.message;
  if (s.input(0) <= fxb_min_n || s.input(0) >= fxb_max_n || s.input(1) <= fzb_min_n ||
      s.input(1) >= fzb_max_n) {
    std::ostringstream os;
    os << "velocity_mps = " << c.velocity_mps << ": steady flight needs (F_Xb, F_Zb) = ("
       << s.input(0) << ", " << s.input(1) << ") N, not inside the input bounds";
    return os.str();
  }
  return {};
}

ForwardFlightMpc::ForwardFlightMpc(const ForwardFlightConfig& config)
    : config_(Validated(config)),
      solver_(std::make_unique<ntg::NtgSolver>(MakeProblem(config_, command_, end_input_),
                                              config_.solver)) {}

void ForwardFlightMpc::ColdGuess(const model::StateVector& x0, const ForwardFlightCommand& cmd,
                                 double theta_end) {
  const double v0 = x0(model::kXDot);
  const double dv = cmd.velocity_mps - v0;
  const double T = std::max(config_.horizon_guess_s, std::abs(dv) / config_.guess_acceleration_mps2);
  auto smooth = [T](double t) {  // 0 -> 1 with zero slope at both ends
    const double s = std::clamp(t / T, 0.0, 1.0);
    return s * s * (3.0 - 2.0 * s);
  };
  // x' blends from v0 to v: x(t) = v0 t + dv (t^2 / T - t^3 / (3 T^2)), relative to x0.
  const Eigen::VectorXd cx = AtGreville(config_.spline, T, [&](double t) {
    return v0 * t + dv * (t * t / T - t * t * t / (3.0 * T * T));
  });
  const double z0 = x0(model::kZ) - cmd.z_m;
  const Eigen::VectorXd cz = AtGreville(config_.spline, T, [&](double t) { return z0 * (1.0 - smooth(t)); });
  const double th0 = x0(model::kTheta);
  const Eigen::VectorXd ct = AtGreville(config_.spline, T, [&](double t) {
    return th0 + (theta_end - th0) * smooth(t);
  });
  solver_->ResetMultipliers();
  solver_->SetHorizon(T);
  solver_->SetGuess({cx, cz, ct});
}

bool ForwardFlightMpc::OnPreviousPlan(double dt_s, const model::StateVector& x0) const {
  const double T = previous_plan_.horizon_s;
  const model::DesiredPoint d =
      model::EvaluateDuctedFanTrajectory(config_.params, previous_plan_, std::min(dt_s, T));
  // Off the plan by more than these, its rest is a poor guess (x itself does not matter:
  // the problem does not depend on the position).
  constexpr double kZ = 0.1, kTheta = 0.1, kSpeed = 0.2, kRate = 0.5;  // m, rad, m/s, rad/s
  return std::abs(x0(model::kZ) - d.state(model::kZ)) <= kZ &&
         std::abs(x0(model::kTheta) - d.state(model::kTheta)) <= kTheta &&
         std::abs(x0(model::kXDot) - d.state(model::kXDot)) <= kSpeed &&
         std::abs(x0(model::kZDot) - d.state(model::kZDot)) <= kSpeed &&
         std::abs(x0(model::kThetaDot) - d.state(model::kThetaDot)) <= kRate;
}

void ForwardFlightMpc::ShiftedGuess(double dt_s, const model::StateVector& x0,
                                    const ForwardFlightCommand& cmd) {
  const model::SplineTrajectory& old = previous_plan_;
  const double T_old = old.horizon_s;
  const double T = std::max(config_.min_horizon_s, T_old - dt_s);
  // The previous plan at t + dt in the new coordinates, flying on steadily past its end.
  auto at = [&](int output, double t) {
    const double tau = t + dt_s;
    const Eigen::VectorXd y = old.EvaluateOutput(output, std::min(tau, T_old), 1);
    double value = y(0);
    if (output == kX && tau > T_old) value += y(1) * (tau - T_old);
    return value - (output == kX ? x0(model::kX) : output == kZ ? cmd.z_m : 0.0);
  };
  // The multipliers carry over, the active set does not: 2 s on, with another start, the
  // old one sent the first QP into long elastic phases (on the stack, 60 s profile: 9 of 70
  // solves ran out of time with it, 4 of 66 without).
  ntg::NtgSolver::Snapshot kept = solver_->Save();
  kept.sqp_active.clear();
  solver_->Restore(kept);
  solver_->SetHorizon(T);
  solver_->SetGuess({AtGreville(config_.spline, T, [&](double t) { return at(kX, t); }),
                     AtGreville(config_.spline, T, [&](double t) { return at(kZ, t); }),
                     AtGreville(config_.spline, T, [&](double t) { return at(kTheta, t); })});
}

PlannerSolution ForwardFlightMpc::Solve(double t_s, const model::StateVector& x0,
                                        const model::InputVector& u_prev,
                                        const ForwardFlightCommand& command) {
  PlannerSolution out;
  out.t0_s = t_s;
  const std::string bad_command = config_.ValidateCommand(command);
  if (!std::isfinite(t_s) || !x0.allFinite() || !bad_command.empty() ||
      (config_.tie_initial_input && !u_prev.allFinite())) {
    out.status = ntg::NtgStatus::kInvalidInput;
    out.message = bad_command.empty() ? "Solve(): non-finite time, state or input"
                                      : "Solve(): command." + bad_command;
    return out;
  }
  const model::SteadyFlight end = model::SolveSteadyFlight(config_.params, command.velocity_mps);
  *command_ = command;  // before any evaluation of the final rows and the cost
  *end_input_ = end.input;
  // Solved relative to (x0, z_c): the model does not depend on the position.
  model::StateVector x_rel = x0;
  x_rel(model::kX) = 0.0;
  x_rel(model::kZ) -= command.z_m;
  const fan_problem::InputBox box = fan_problem::InputBoxOf(config_);
  const std::vector<std::vector<double>> initial =
      fan_problem::InitialValues(config_.params, x_rel, u_prev, config_.tie_initial_input ? &box : nullptr);
  if (!solver_->SetInitialValues(kX, initial[kX]) || !solver_->SetInitialValues(kZ, initial[kZ]) ||
      !solver_->SetInitialValues(kTheta, initial[kTheta]) ||
      !solver_->SetFinalValues(kTheta, {end.theta_rad, 0.0})) {
    out.status = ntg::NtgStatus::kInvalidInput;
    out.message = "Solve(): boundary values rejected";
    return out;
  }
  // Warm: the rest of the previous plan under the same command, and its multipliers.
  const bool warm = has_previous_ && command.velocity_mps == previous_.velocity_mps &&
                    command.z_m == previous_.z_m && t_s >= previous_t_s_ &&
                    OnPreviousPlan(t_s - previous_t_s_, x0);
  if (warm) ShiftedGuess(t_s - previous_t_s_, x0, command);
  fan_problem::WarmSolveReport report;
  const ntg::NtgResult r = fan_problem::WarmStartedSolve(
      solver_.get(), warm, [&] { ColdGuess(x0, command, end.theta_rad); },
      config_.solver.max_solve_time_s, ntg::kInf, &report);
  out.warm_started = report.warm_started;
  CopyResult(r, &out);
  if (!out.trajectory.outputs.empty()) {
    out.trajectory.outputs[kX].coefficients.array() += x0(model::kX);
    out.trajectory.outputs[kZ].coefficients.array() += command.z_m;
  }
  has_previous_ = r.ok();
  previous_ = command;
  previous_t_s_ = t_s;
  previous_plan_ = out.trajectory;
  if (!r.ok()) solver_->ResetMultipliers();
  return out;
}

}  // namespace harrier::planner
