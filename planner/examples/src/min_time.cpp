#include "harrier/examples/min_time.hpp"

#include <cmath>
#include <stdexcept>

#include "harrier/model/ducted_fan_flat.hpp"

namespace harrier::examples {
namespace {

struct TimeCost {
  template <typename T>
  bool operator()(const T* /*z*/, const T& horizon, T* r) const {
    using std::sqrt;
    r[0] = sqrt(2.0 * horizon);
    return true;
  }
};

struct MinTimeConstraints {
  model::DuctedFanParams params;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    model::DuctedFanFromFlat(params, z, static_cast<T*>(nullptr), g + 1, g);
    g[0] /= params.r_f_m;  // Phi / r_f [N]
    return true;
  }
};

}  // namespace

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
  const ntg::OutputSpec out{cfg.spline, model::kDuctedFanMaxDerivative};
  p.outputs = {out, out, out};
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_guess_s;
  p.free_final_time = true;
  p.initial_values = {{cfg.x0_m, 0, 0}, {cfg.z0_m, 0, 0}, {M_PI / 2, 0}};
  p.final_values = {{cfg.xf_m, 0, 0}, {cfg.zf_m, 0, 0}, {M_PI / 2, 0}};
  p.final_cost = ntg::MakeAutoDiffPointFunction<1, model::kDuctedFanFlatDim>(TimeCost{}, 0);  // no Z at all
  ntg::PointConstraint c;
  c.function = ntg::MakeAutoDiffPointFunction<3, model::kDuctedFanFlatDim>(MinTimeConstraints{cfg.params},
                                                                 model::kDuctedFanNonlinearFlat);
  c.lower = Eigen::Vector3d(0.0, cfg.fxb_min_n, cfg.fzb_min_n);
  c.upper = Eigen::Vector3d(0.0, cfg.fxb_max_n, cfg.fzb_max_n);
  p.trajectory_constraints.push_back(std::move(c));
  return p;
}

std::vector<Eigen::VectorXd> MinTimeLinearGuess(const MinTimeConfig& cfg) {
  const int n = cfg.spline.NumCoefficients();
  const Eigen::VectorXd ramp = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  return {Eigen::VectorXd::Constant(n, cfg.x0_m) + (cfg.xf_m - cfg.x0_m) * ramp,
          Eigen::VectorXd::Constant(n, cfg.z0_m) + (cfg.zf_m - cfg.z0_m) * ramp,
          Eigen::VectorXd::Constant(n, M_PI / 2)};
}

}  // namespace harrier::examples
