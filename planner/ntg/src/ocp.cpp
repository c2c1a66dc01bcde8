#include "harrier/ntg/ocp.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace harrier::ntg {

LinearPointFunction::LinearPointFunction(Eigen::MatrixXd a, Eigen::VectorXd b, Eigen::VectorXd c)
    : a_(std::move(a)), b_(std::move(b)), c_(std::move(c)) {}

bool LinearPointFunction::Evaluate(const double* z, double horizon_s, double* values,
                                   double* jacobian) const {
  const int n = NumValues();
  const int nz = NumFlat();
  Eigen::Map<Eigen::VectorXd>(values, n) =
      a_ * Eigen::Map<const Eigen::VectorXd>(z, nz) + b_ * horizon_s + c_;
  if (jacobian != nullptr) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
        jacobian, n, nz + 1);
    j.leftCols(nz) = a_;
    j.col(nz) = b_;
  }
  return true;
}

bool FindNonlinearEntries(const PointFunction& f, double horizon_s, const Eigen::VectorXd& center,
                          std::vector<char>* nonlinear) {
  const int nf = f.NumFlat();
  const int nv = f.NumValues();
  const int cols = nf + 1;
  nonlinear->assign(nf, 0);
  // Deterministic probes (a fixed seed): the same problem always gets the same structure.
  std::mt19937 rng(20001);
  std::uniform_real_distribution<double> offset(-1.5, 1.5);
  std::vector<double> values(nv), jac(static_cast<size_t>(nv) * cols), jac_k(jac.size());
  auto finite = [](const std::vector<double>& x) {
    return std::all_of(x.begin(), x.end(), [](double e) { return std::isfinite(e); });
  };
  constexpr int kProbes = 4;
  int probed = 0;
  for (int p = 0; p < kProbes; ++p) {
    Eigen::VectorXd z(nf);
    for (int k = 0; k < nf; ++k) z(k) = center(k) + offset(rng) * (1.0 + std::abs(center(k)));
    if (!f.Evaluate(z.data(), horizon_s, values.data(), jac.data()) || !finite(jac)) continue;
    ++probed;
    for (int k = 0; k < nf; ++k) {
      if ((*nonlinear)[k]) continue;
      Eigen::VectorXd zk = z;
      zk(k) += 0.3 * (1.0 + std::abs(z(k)));
      if (!f.Evaluate(zk.data(), horizon_s, values.data(), jac_k.data()) || !finite(jac_k)) {
        (*nonlinear)[k] = 1;  // defined at z but not at z + h e_k: not affine in z_k
        continue;
      }
      for (size_t e = 0; e < jac.size(); ++e) {
        const double size = std::max(std::abs(jac[e]), std::abs(jac_k[e]));
        if (std::abs(jac_k[e] - jac[e]) > 1e-9 * (1.0 + size)) {
          (*nonlinear)[k] = 1;
          break;
        }
      }
    }
  }
  if (probed == 0) nonlinear->assign(nf, 1);
  return probed > 0;
}

int OcpProblem::NumFlat() const {
  int n = 0;
  for (const auto& o : outputs) n += o.max_derivative + 1;
  return n;
}

int OcpProblem::FlatOffset(int output) const {
  int n = 0;
  for (int j = 0; j < output; ++j) n += outputs[j].max_derivative + 1;
  return n;
}

namespace {

std::string CheckConstraint(const PointConstraint& c, int num_flat, const std::string& name) {
  if (!c.function) return name + ".function = null: must be set";
  if (c.function->NumFlat() != num_flat) {
    return name + ".function NumFlat() = " + std::to_string(c.function->NumFlat()) +
           ": must equal the problem's flat dimension " + std::to_string(num_flat);
  }
  const int n = c.function->NumValues();
  if (c.lower.size() != n || c.upper.size() != n) {
    return name + ".lower/upper size: must equal NumValues() = " + std::to_string(n);
  }
  for (int i = 0; i < n; ++i) {
    if (std::isnan(c.lower(i)) || std::isnan(c.upper(i)) || c.lower(i) > c.upper(i)) {
      return name + ".lower(" + std::to_string(i) + ") = " + std::to_string(c.lower(i)) +
             ", upper = " + std::to_string(c.upper(i)) + ": need lower <= upper, no NaN";
    }
    if (c.lower(i) == c.upper(i) && std::isinf(c.lower(i))) {
      return name + ".lower(" + std::to_string(i) + ") = upper = " + std::to_string(c.lower(i)) +
             ": an equality needs a finite value";
    }
  }
  return {};
}

}  // namespace

std::string OcpProblem::Validate() const {
  if (outputs.empty()) return "outputs: at least one output is required";
  for (size_t j = 0; j < outputs.size(); ++j) {
    const std::string name = "outputs[" + std::to_string(j) + "]";
    const std::string e = outputs[j].spline.Validate();
    if (!e.empty()) return name + ".spline." + e;
    if (outputs[j].max_derivative < 0 || outputs[j].max_derivative > outputs[j].spline.order - 1) {
      return name + ".max_derivative = " + std::to_string(outputs[j].max_derivative) +
             ": must be in [0, order - 1]";
    }
    const int r0 = j < initial_values.size() ? static_cast<int>(initial_values[j].size()) : 0;
    const int r1 = j < final_values.size() ? static_cast<int>(final_values[j].size()) : 0;
    const auto& s = outputs[j].spline;
    if (r0 > s.order - 1 || r1 > s.order - 1) {
      return name + ": at most order - 1 = " + std::to_string(s.order - 1) +
             " boundary derivatives can be eliminated at each end";
    }
    if (r0 + r1 > s.NumCoefficients()) {
      return name + ": " + std::to_string(r0 + r1) + " boundary values exceed the " +
             std::to_string(s.NumCoefficients()) + " coefficients";
    }
    if (s.intervals == 1 && r0 + r1 > s.order) {
      return name + ": boundary values overlap on a single interval";
    }
    for (const auto* vals : {j < initial_values.size() ? &initial_values[j] : nullptr,
                             j < final_values.size() ? &final_values[j] : nullptr}) {
      if (vals == nullptr) continue;
      for (double x : *vals) {
        if (!std::isfinite(x)) return name + ": boundary values must be finite";
      }
    }
  }
  if (initial_values.size() > outputs.size() || final_values.size() > outputs.size()) {
    return "initial_values/final_values: more entries than outputs";
  }
  if (num_breakpoints < 2) {
    return "num_breakpoints = " + std::to_string(num_breakpoints) + ": must be >= 2";
  }
  if (intermediate_points < 0 || intermediate_points > 100) {
    return "intermediate_points = " + std::to_string(intermediate_points) + ": must be in [0, 100]";
  }
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) {
    return "horizon_s = " + std::to_string(horizon_s) + ": must be finite and > 0";
  }
  const int nz = NumFlat();
  for (const auto* f : {initial_cost.get(), integrated_cost.get(), final_cost.get()}) {
    if (f != nullptr && f->NumFlat() != nz) {
      return "cost NumFlat() = " + std::to_string(f->NumFlat()) +
             ": must equal the problem's flat dimension " + std::to_string(nz);
    }
  }
  for (size_t i = 0; i < initial_constraints.size(); ++i) {
    auto e = CheckConstraint(initial_constraints[i], nz, "initial_constraints[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  for (size_t i = 0; i < trajectory_constraints.size(); ++i) {
    auto e = CheckConstraint(trajectory_constraints[i], nz,
                             "trajectory_constraints[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  for (size_t i = 0; i < final_constraints.size(); ++i) {
    auto e = CheckConstraint(final_constraints[i], nz, "final_constraints[" + std::to_string(i) + "]");
    if (!e.empty()) return e;
  }
  if (!initial_cost && !integrated_cost && !final_cost) {
    return "costs: at least one of initial_cost, integrated_cost, final_cost is required";
  }
  return {};
}

}  // namespace harrier::ntg
