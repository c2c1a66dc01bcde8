// Collocation comparator: NTG's van der Pol problem (van_der_pol.hpp).
#include <stdexcept>

#include "collocation_ipopt.hpp"
#include "collocation_nlp.hpp"
#include "harrier/collocation/collocation.hpp"

namespace harrier::collocation {
namespace {

// x = (x1, x2), u = (u); L = 1/2 (x1^2 + x2^2 + u^2); final row a1 x1 + a2 x2 (= b by bounds).
struct VanDerPolModel {
  static constexpr int kNx = 2;
  static constexpr int kNu = 1;
  static constexpr int kNumFinal = 1;
  double a1 = -1.0, a2 = 1.0;
  template <typename T>
  void Dynamics(const T* x, const T* u, T* x_dot) const {
    examples::VanDerPolDynamics(x, u, x_dot);
  }
  template <typename T>
  T StageCost(const T* x, const T* u) const {
    return 0.5 * (x[0] * x[0] + x[1] * x[1] + u[0] * u[0]);
  }
  template <typename T>
  T TerminalCost(const T* /*x*/, const T& /*horizon*/) const {
    return T(0.0);
  }
  template <typename T>
  void FinalConstraint(const T* x, const T& /*horizon*/, T* g) const {
    g[0] = a1 * x[0] + a2 * x[1];
  }
};

using Nlp = internal::CollocationNlp<VanDerPolModel>;

}  // namespace

struct VanDerPolCollocation::Impl {
  examples::VanDerPolConfig config;
  internal::IpoptRunner runner;
  Ipopt::SmartPtr<Nlp> nlp;
  bool has_previous = false;
  Impl(const examples::VanDerPolConfig& c, const CollocationOptions& o) : config(c), runner(o) {}
};

VanDerPolCollocation::VanDerPolCollocation(const examples::VanDerPolConfig& config, int num_nodes,
                                           const CollocationOptions& options) {
  const std::string err = config.Validate();
  if (!err.empty()) throw std::invalid_argument("VanDerPolCollocation(): config." + err);
  if (num_nodes == 0) num_nodes = config.num_breakpoints;
  if (num_nodes < 2) throw std::invalid_argument("VanDerPolCollocation(): num_nodes must be >= 2");
  impl_ = std::make_unique<Impl>(config, options);
  impl_->nlp = new Nlp(VanDerPolModel{config.final_a1, config.final_a2}, num_nodes, false);
  Nlp& nlp = *impl_->nlp;
  nlp.horizon_s = config.horizon_s;
  nlp.lower(0) = nlp.upper(0) = config.x1_0;
  nlp.lower(1) = nlp.upper(1) = config.x2_0;
  nlp.final_lower(0) = nlp.final_upper(0) = config.final_b;
}

VanDerPolCollocation::~VanDerPolCollocation() = default;

CollocationResult VanDerPolCollocation::Solve(bool warm) {
  Nlp& nlp = *impl_->nlp;
  const int n = nlp.num_nodes();
  warm = warm && impl_->has_previous;
  if (warm) {
    nlp.StartFromLastSolution();
  } else {
    nlp.w0.setZero();
    for (int i = 0; i < n; ++i) nlp.w0(i * Nlp::kNode) = impl_->config.x1_0;
  }
  const internal::IpoptRun run = impl_->runner.Run(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(impl_->nlp)), warm);
  CollocationResult r = internal::ResultFrom(run, nlp, Eigen::VectorXd::Zero(Nlp::kNx));
  impl_->has_previous = r.ok();
  return r;
}

}  // namespace harrier::collocation
