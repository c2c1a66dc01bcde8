#include "harrier/examples/van_der_pol.hpp"

#include <cmath>
#include <stdexcept>

#include "van_der_pol_cost.hpp"

namespace harrier::examples {

std::string VanDerPolConfig::Validate() const {
  auto bad = [](const char* f, double v, const char* rule) {
    return std::string(f) + " = " + std::to_string(v) + ": " + rule;
  };
  const std::string e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.order < 3) return bad("spline.order", spline.order, "must be >= 3 (second derivatives)");
  // Two initial values are eliminated; one more coefficient is needed for the final constraint.
  if (spline.NumCoefficients() < 3) {
    return bad("spline coefficients", spline.NumCoefficients(), "must be >= 3");
  }
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) return bad("horizon_s", horizon_s, "must be finite and > 0");
  if (num_breakpoints < 2) return bad("num_breakpoints", num_breakpoints, "must be >= 2");
  if (!std::isfinite(x1_0)) return bad("x1_0", x1_0, "must be finite");
  if (!std::isfinite(x2_0)) return bad("x2_0", x2_0, "must be finite");
  if (!std::isfinite(final_b)) return bad("final_b", final_b, "must be finite");
  if (!std::isfinite(final_a1) || !std::isfinite(final_a2) || (final_a1 == 0.0 && final_a2 == 0.0)) {
    return bad("final_a1", final_a1, "final_a1, final_a2 must be finite and not both 0");
  }
  return {};
}

ntg::OcpProblem MakeVanDerPolProblem(const VanDerPolConfig& cfg) {
  const std::string err = cfg.Validate();
  if (!err.empty()) throw std::invalid_argument("MakeVanDerPolProblem(): config." + err);
  ntg::OcpProblem p;
  p.outputs = {{cfg.spline, 2}};
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_s;
  p.initial_values = {{cfg.x1_0, cfg.x2_0}};
  p.integrated_cost = MakeVanDerPolStageCost();
  // a1 z(T) + a2 z'(T) - b = 0 (linear in the flat vector).
  Eigen::MatrixXd a(1, kVanDerPolFlatDim);
  a << cfg.final_a1, cfg.final_a2, 0.0;
  ntg::PointConstraint c;
  c.function = std::make_unique<ntg::LinearPointFunction>(a, Eigen::VectorXd::Zero(1),
                                                     Eigen::VectorXd::Constant(1, -cfg.final_b));
  c.lower = Eigen::VectorXd::Zero(1);
  c.upper = Eigen::VectorXd::Zero(1);
  p.final_constraints.push_back(std::move(c));
  return p;
}

std::vector<Eigen::VectorXd> VanDerPolGuess(const VanDerPolConfig& cfg) {
  return {Eigen::VectorXd::Constant(cfg.spline.NumCoefficients(), cfg.x1_0)};
}

}  // namespace harrier::examples
