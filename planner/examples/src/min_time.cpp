#include "harrier/examples/min_time.hpp"

#include <cmath>
#include <stdexcept>

#include "harrier/fan_problem/fan_problem.hpp"
#include "harrier/model/angle.hpp"

namespace harrier::examples {

std::string MinTimeConfig::Validate() const {
  std::string e = params.Validate();
  if (!e.empty()) return "params." + e;
  e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.NumCoefficients() < 7) return "spline: needs >= 7 coefficients (6 fixed for x and z)";
  if (!(horizon_guess_s > 0.0)) return "horizon_guess_s = " + std::to_string(horizon_guess_s) + ": must be > 0";
  if (num_breakpoints < 2) return "num_breakpoints: must be >= 2";
  if (!(fxb_min_n < params.mg_eff_n && params.mg_eff_n < fxb_max_n)) return "fxb bounds: must contain m g_eff";
  if (!(fzb_min_n < 0.0 && 0.0 < fzb_max_n)) return "fzb bounds: must contain 0";
  return {};
}

ntg::OcpProblem MakeMinTimeProblem(const MinTimeConfig& cfg) {
  const std::string err = cfg.Validate();
  if (!err.empty()) throw std::invalid_argument("MakeMinTimeProblem(): config." + err);
  ntg::OcpProblem p;
  p.outputs = fan_problem::Outputs(cfg.spline);
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_guess_s;
  p.free_final_time = true;
  p.initial_values = {{cfg.x0_m, 0, 0}, {cfg.z0_m, 0, 0}, {model::kPi / 2, 0}};
  p.final_values = {{cfg.xf_m, 0, 0}, {cfg.zf_m, 0, 0}, {model::kPi / 2, 0}};
  p.final_cost = fan_problem::TimeCost();
  const auto flat = std::make_shared<fan_problem::FlatMapMemo>(cfg.params);
  p.trajectory_constraints.push_back(fan_problem::DynamicsConstraint(flat));
  p.trajectory_constraints.push_back(
      fan_problem::InputConstraint(flat, fan_problem::InputBoxOf(cfg), /*also_between=*/false));
  return p;
}

std::vector<Eigen::VectorXd> MinTimeLinearGuess(const MinTimeConfig& cfg) {
  const int n = cfg.spline.NumCoefficients();
  const Eigen::VectorXd ramp = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  return {Eigen::VectorXd::Constant(n, cfg.x0_m) + (cfg.xf_m - cfg.x0_m) * ramp,
          Eigen::VectorXd::Constant(n, cfg.z0_m) + (cfg.zf_m - cfg.z0_m) * ramp,
          Eigen::VectorXd::Constant(n, model::kPi / 2)};
}

}  // namespace harrier::examples
