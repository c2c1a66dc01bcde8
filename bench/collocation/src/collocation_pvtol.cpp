// Collocation comparator: the unconstrained PVTOL regulation (pvtol_flat.hpp,
// MakePvtolRegulation), states (x, y, theta, x', y', theta'), inputs (f1, f2), c = 0 as
// NTG's flat map assumes.
#include <stdexcept>

#include "collocation_ipopt.hpp"
#include "collocation_nlp.hpp"
#include "harrier/collocation/collocation.hpp"

namespace harrier::collocation {
namespace {

// Eq. (3) with c = 0; L = 1/2 (|x|_Q^2 + |u - u_hover|_R^2), phi = 1/2 |x(T)|_P^2.
struct PvtolModel {
  static constexpr int kNx = 6;
  static constexpr int kNu = 2;
  static constexpr int kNumFinal = 0;
  model::PvtolParams params;
  Eigen::Matrix<double, 6, 1> q, p;
  Eigen::Vector2d r, u_hover;
  template <typename T>
  void Dynamics(const T* x, const T* u, T* x_dot) const {
    using std::cos;
    using std::sin;
    const T s = sin(x[2]);
    const T c = cos(x[2]);
    x_dot[0] = x[3];
    x_dot[1] = x[4];
    x_dot[2] = x[5];
    x_dot[3] = (u[0] * c - u[1] * s) / params.mass_kg;
    x_dot[4] = (u[0] * s + u[1] * c) / params.mass_kg - params.g_m_s2;
    x_dot[5] = params.r_m * u[0] / params.inertia_kg_m2;
  }
  template <typename T>
  T StageCost(const T* x, const T* u) const {
    T sum = T(0.0);
    for (int i = 0; i < 6; ++i) sum += q(i) * x[i] * x[i];
    for (int i = 0; i < 2; ++i) sum += r(i) * (u[i] - u_hover(i)) * (u[i] - u_hover(i));
    return 0.5 * sum;
  }
  template <typename T>
  T TerminalCost(const T* x, const T& /*horizon*/) const {
    T sum = T(0.0);
    for (int i = 0; i < 6; ++i) sum += p(i) * x[i] * x[i];
    return 0.5 * sum;
  }
  template <typename T>
  void FinalConstraint(const T* /*x*/, const T& /*horizon*/, T* /*g*/) const {}
};

using Nlp = internal::CollocationNlp<PvtolModel>;

}  // namespace

struct PvtolRegulationCollocation::Impl {
  examples::PvtolRegulationConfig config;
  internal::IpoptRunner runner;
  Ipopt::SmartPtr<Nlp> nlp;
  bool has_previous = false;
  double x0_m = 0.0, y0_m = 0.0;
  Impl(const examples::PvtolRegulationConfig& c, const CollocationOptions& o) : config(c), runner(o) {}
};

PvtolRegulationCollocation::PvtolRegulationCollocation(const examples::PvtolRegulationConfig& config,
                                                       const CollocationOptions& options) {
  const std::string err = config.Validate();
  if (!err.empty()) throw std::invalid_argument("PvtolRegulationCollocation(): config." + err);
  impl_ = std::make_unique<Impl>(config, options);
  PvtolModel m;
  m.params = config.params;
  m.q = config.q_diag;
  m.p = config.p_diag;
  m.r = config.r_diag;
  m.u_hover << 0.0, config.params.mass_kg * config.params.g_m_s2;
  impl_->nlp = new Nlp(m, config.num_breakpoints, false);
  impl_->nlp->horizon_s = config.horizon_s;
  SetStart(config.x0_m, config.y0_m);
}

PvtolRegulationCollocation::~PvtolRegulationCollocation() = default;

void PvtolRegulationCollocation::SetStart(double x0_m, double y0_m) {
  Nlp& nlp = *impl_->nlp;
  impl_->x0_m = x0_m;
  impl_->y0_m = y0_m;
  const double start[6] = {x0_m, y0_m, 0, 0, 0, 0};  // a hover: theta and the rates zero
  for (int i = 0; i < 6; ++i) nlp.lower(i) = nlp.upper(i) = start[i];
}

CollocationResult PvtolRegulationCollocation::Solve(bool warm) {
  Nlp& nlp = *impl_->nlp;
  const int n = nlp.num_nodes();
  warm = warm && impl_->has_previous;
  if (warm) {
    nlp.StartFromLastSolution();
  } else {
    nlp.w0.setZero();
    for (int i = 0; i < n; ++i) {  // every node at the start hover
      nlp.w0(i * Nlp::kNode) = impl_->x0_m;
      nlp.w0(i * Nlp::kNode + 1) = impl_->y0_m;
      nlp.w0(i * Nlp::kNode + Nlp::kNx + 1) = impl_->config.params.mass_kg * impl_->config.params.g_m_s2;
    }
  }
  const internal::IpoptRun run = impl_->runner.Run(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(impl_->nlp)), warm);
  CollocationResult r = internal::ResultFrom(run, nlp, Eigen::VectorXd::Zero(Nlp::kNx));
  impl_->has_previous = r.ok();
  return r;
}

}  // namespace harrier::collocation
