#include "harrier/examples/pvtol_flat.hpp"

#include <cmath>
#include <stdexcept>

namespace harrier::examples {
namespace {

// Residuals sqrt(Q) (x - x_f), sqrt(R) (u - u_hover) of the integrated cost.
struct PvtolTrackingCost {
  model::PvtolParams params;
  Eigen::Matrix<double, 6, 1> x_ref, sqrt_q;
  Eigen::Vector2d u_ref, sqrt_r;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    T x[6], u[2];
    PvtolFromFlat(params, z, x, u);
    for (int i = 0; i < 6; ++i) r[i] = sqrt_q(i) * (x[i] - x_ref(i));
    for (int i = 0; i < 2; ++i) r[6 + i] = sqrt_r(i) * (u[i] - u_ref(i));
    return true;
  }
};

// Residuals sqrt(P) x(T) of the terminal cost.
struct PvtolTerminalCost {
  model::PvtolParams params;
  Eigen::Matrix<double, 6, 1> sqrt_p;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    T x[6], u[2];
    PvtolFromFlat(params, z, x, u);
    for (int i = 0; i < 6; ++i) r[i] = sqrt_p(i) * x[i];
    return true;
  }
};

// The flat map is nonlinear in z1'', z1''', z1'''' and z2'', .., z2'''' (theta and its
// derivatives); the positions and velocities of z enter linearly (eq. 5). The state alone
// (theta, theta') does not reach the fourth derivatives.
constexpr uint64_t kPvtolNonlinearFlat = (uint64_t{7} << 2) | (uint64_t{7} << 7);
constexpr uint64_t kPvtolStateNonlinearFlat = (uint64_t{3} << 2) | (uint64_t{3} << 7);

struct PvtolInput {
  model::PvtolParams params;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* u) const {
    T x[6];
    PvtolFromFlat(params, z, x, u);
    return true;
  }
};

}  // namespace

std::string PvtolPointToPointConfig::Validate() const {
  std::string e = params.Validate();
  if (!e.empty()) return "params." + e;
  e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.NumCoefficients() < 9) return "spline: needs >= 9 coefficients (8 are fixed by the end states)";
  if (spline.order < 5) return "spline.order: must be >= 5 (fourth derivatives)";
  if (!(horizon_s > 0.0)) return "horizon_s = " + std::to_string(horizon_s) + ": must be > 0";
  if (num_breakpoints < 2) return "num_breakpoints: must be >= 2";
  if ((q_diag.array() < 0).any() || (r_diag.array() < 0).any()) return "q_diag, r_diag: must be >= 0";
  if ((u_lower.array() > u_upper.array()).any()) return "u_lower: must be <= u_upper";
  return {};
}

ntg::OcpProblem MakePvtolPointToPoint(const PvtolPointToPointConfig& cfg) {
  const std::string err = cfg.Validate();
  if (!err.empty()) throw std::invalid_argument("MakePvtolPointToPoint(): config." + err);
  const double eps = cfg.params.Epsilon();
  ntg::OcpProblem p;
  p.outputs = {{cfg.spline, 4}, {cfg.spline, 4}};
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_s;
  // Hover: theta = 0, so z = (x, y + eps) with zero derivatives 1..3.
  p.initial_values = {{cfg.x0_m, 0, 0, 0}, {cfg.y0_m + eps, 0, 0, 0}};
  p.final_values = {{cfg.xf_m, 0, 0, 0}, {cfg.yf_m + eps, 0, 0, 0}};
  PvtolTrackingCost cost;
  cost.params = cfg.params;
  cost.x_ref << cfg.xf_m, cfg.yf_m, 0, 0, 0, 0;
  cost.sqrt_q = cfg.q_diag.cwiseSqrt();
  cost.u_ref << 0.0, cfg.params.mass_kg * cfg.params.g_m_s2;
  cost.sqrt_r = cfg.r_diag.cwiseSqrt();
  p.integrated_cost = ntg::MakeAutoDiffPointFunction<8, kPvtolFlatDim>(cost);
  ntg::PointConstraint bounds;
  bounds.function = ntg::MakeAutoDiffPointFunction<2, kPvtolFlatDim>(PvtolInput{cfg.params});
  bounds.lower = cfg.u_lower;
  bounds.upper = cfg.u_upper;
  p.trajectory_constraints.push_back(std::move(bounds));
  return p;
}

std::vector<Eigen::VectorXd> PvtolLinearGuess(const PvtolPointToPointConfig& cfg) {
  const int n = cfg.spline.NumCoefficients();
  const double eps = cfg.params.Epsilon();
  const Eigen::VectorXd ramp = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  return {Eigen::VectorXd::Constant(n, cfg.x0_m) + (cfg.xf_m - cfg.x0_m) * ramp,
          Eigen::VectorXd::Constant(n, cfg.y0_m + eps) + (cfg.yf_m - cfg.y0_m) * ramp};
}

std::string PvtolRegulationConfig::Validate() const {
  std::string e = params.Validate();
  if (!e.empty()) return "params." + e;
  e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.order < 5) return "spline.order: must be >= 5 (fourth derivatives)";
  if (spline.NumCoefficients() < 5) return "spline: needs >= 5 coefficients (4 are fixed by the start)";
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) return "horizon_s: must be finite and > 0";
  if (num_breakpoints < 2) return "num_breakpoints: must be >= 2";
  if ((q_diag.array() < 0).any() || (r_diag.array() < 0).any() || (p_diag.array() < 0).any()) {
    return "q_diag, r_diag, p_diag: must be >= 0";
  }
  return {};
}

std::vector<std::vector<double>> PvtolHoverInitialValues(const PvtolRegulationConfig& cfg, double x0_m,
                                                         double y0_m) {
  return {{x0_m, 0, 0, 0}, {y0_m + cfg.params.Epsilon(), 0, 0, 0}};
}

ntg::OcpProblem MakePvtolRegulation(const PvtolRegulationConfig& cfg) {
  const std::string err = cfg.Validate();
  if (!err.empty()) throw std::invalid_argument("MakePvtolRegulation(): config." + err);
  ntg::OcpProblem p;
  p.outputs = {{cfg.spline, 4}, {cfg.spline, 4}};
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_s;
  p.initial_values = PvtolHoverInitialValues(cfg, cfg.x0_m, cfg.y0_m);
  const uint64_t no_claim = ~uint64_t{0};
  PvtolTrackingCost cost;
  cost.params = cfg.params;
  cost.x_ref.setZero();
  cost.sqrt_q = cfg.q_diag.cwiseSqrt();
  cost.u_ref << 0.0, cfg.params.mass_kg * cfg.params.g_m_s2;
  cost.sqrt_r = cfg.r_diag.cwiseSqrt();
  p.integrated_cost = ntg::MakeAutoDiffPointFunction<8, kPvtolFlatDim>(
      cost, cfg.declare_structure ? kPvtolNonlinearFlat : no_claim);
  p.final_cost = ntg::MakeAutoDiffPointFunction<6, kPvtolFlatDim>(
      PvtolTerminalCost{cfg.params, cfg.p_diag.cwiseSqrt()},
      cfg.declare_structure ? kPvtolStateNonlinearFlat : no_claim);
  return p;
}

std::vector<Eigen::VectorXd> PvtolRegulationGuess(const PvtolRegulationConfig& cfg) {
  const int n = cfg.spline.NumCoefficients();
  return {Eigen::VectorXd::Constant(n, cfg.x0_m), Eigen::VectorXd::Constant(n, cfg.y0_m + cfg.params.Epsilon())};
}

}  // namespace harrier::examples
