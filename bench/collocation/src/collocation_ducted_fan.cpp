// Collocation comparator on the ducted fan of eq. (20): the paper's hover MPC (sec. 5.3,
// eq. 21) and the minimum-time problem (sec. 5.2), dynamics from
// model::DuctedFanAccelerations (the model the NTG formulations and the plant use).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "collocation_ipopt.hpp"
#include "collocation_nlp.hpp"
#include "harrier/collocation/collocation.hpp"
#include "harrier/model/angle.hpp"

namespace harrier::collocation {
namespace {

constexpr int kNx = model::kStateDim;
constexpr int kNu = model::kInputDim;

template <typename T>
void DuctedFanDynamics(const model::DuctedFanParams& p, const T* x, const T* u, T* x_dot) {
  Eigen::Matrix<T, kNx, 1> q;
  for (int i = 0; i < kNx; ++i) q(i) = x[i];
  Eigen::Matrix<T, kNu, 1> v;
  for (int j = 0; j < kNu; ++j) v(j) = u[j];
  const Eigen::Matrix<T, 3, 1> acc = model::DuctedFanAccelerations<T>(p, q, v);
  x_dot[0] = x[3];
  x_dot[1] = x[4];
  x_dot[2] = x[5];
  x_dot[3] = acc(0);
  x_dot[4] = acc(1);
  x_dot[5] = acc(2);
}

// Target-relative states: q = 1/2 (x_hat'Q x_hat + u_hat'R u_hat), V = gamma x_hat'P x_hat.
struct HoverModel {
  static constexpr int kNx = harrier::collocation::kNx;
  static constexpr int kNu = harrier::collocation::kNu;
  static constexpr int kNumFinal = 0;
  model::DuctedFanParams params;
  Eigen::Matrix<double, 6, 1> q_diag;
  Eigen::Vector2d r_diag;
  model::StateMatrix gamma_p;
  template <typename T>
  void Dynamics(const T* x, const T* u, T* x_dot) const {
    DuctedFanDynamics(params, x, u, x_dot);
  }
  template <typename T>
  T StageCost(const T* x, const T* u) const {
    T c(0.0);
    for (int i = 0; i < kNx; ++i) {
      const T e = i == model::kTheta ? x[i] - model::kPi / 2 : x[i];
      c += 0.5 * q_diag(i) * e * e;
    }
    const T du = u[0] - params.mg_eff_n;
    return c + 0.5 * (r_diag(0) * du * du + r_diag(1) * u[1] * u[1]);
  }
  template <typename T>
  T TerminalCost(const T* x, const T& /*horizon*/) const {
    T e[kNx];
    for (int i = 0; i < kNx; ++i) e[i] = i == model::kTheta ? x[i] - model::kPi / 2 : x[i];
    T v(0.0);
    for (int i = 0; i < kNx; ++i) {
      for (int j = 0; j < kNx; ++j) {
        if (gamma_p(i, j) != 0.0) v += gamma_p(i, j) * e[i] * e[j];
      }
    }
    return v;
  }
  template <typename T>
  void FinalConstraint(const T* /*x*/, const T& /*horizon*/, T* /*g*/) const {}
};

// Cost T; the end states are variable bounds.
struct MinTimeModel {
  static constexpr int kNx = harrier::collocation::kNx;
  static constexpr int kNu = harrier::collocation::kNu;
  static constexpr int kNumFinal = 0;
  model::DuctedFanParams params;
  template <typename T>
  void Dynamics(const T* x, const T* u, T* x_dot) const {
    DuctedFanDynamics(params, x, u, x_dot);
  }
  template <typename T>
  T StageCost(const T* /*x*/, const T* /*u*/) const {
    return T(0.0);
  }
  template <typename T>
  T TerminalCost(const T* /*x*/, const T& horizon) const {
    return horizon;
  }
  template <typename T>
  void FinalConstraint(const T* /*x*/, const T& /*horizon*/, T* /*g*/) const {}
};

using HoverNlp = internal::CollocationNlp<HoverModel>;
using MinTimeNlp = internal::CollocationNlp<MinTimeModel>;
constexpr int kNode = HoverNlp::kNode;

// Per-node blocks of `values` (block size `size`, `count` blocks) sampled at block
// position i + shift (linear interpolation, held at the last block).
Eigen::VectorXd ShiftBlocks(const Eigen::VectorXd& values, int size, int count, double shift) {
  Eigen::VectorXd out = values;
  for (int i = 0; i < count; ++i) {
    const double s = std::min(i + shift, static_cast<double>(count - 1));
    const int j = std::min(static_cast<int>(std::floor(s)), count - 1);
    const int j1 = std::min(j + 1, count - 1);
    const double a = s - j;
    out.segment(i * size, size) = (1.0 - a) * values.segment(j * size, size) + a * values.segment(j1 * size, size);
  }
  return out;
}


}  // namespace

// ---------------------------------------------------------------------------------------
struct HoverMpcCollocation::Impl {
  planner::HoverMpcConfig config;
  planner::HoverClf clf;
  internal::IpoptRunner runner;
  Ipopt::SmartPtr<HoverNlp> nlp;
  bool has_previous = false;
  double t_prev_s = 0.0;
  planner::HoverTarget target_prev;
  Impl(const planner::HoverMpcConfig& c, const CollocationOptions& o) : config(c), runner(o) {}
};

HoverMpcCollocation::HoverMpcCollocation(const planner::HoverMpcConfig& config,
                                         const CollocationOptions& options) {
  const std::string err = config.Validate();
  if (!err.empty()) throw std::invalid_argument("HoverMpcCollocation(): config." + err);
  impl_ = std::make_unique<Impl>(config, options);
  impl_->clf = planner::ComputeHoverClf(config.params, config.q_diag, config.r_diag, config.clf_gamma);
  if (!impl_->clf.ok) throw std::invalid_argument("HoverMpcCollocation(): " + impl_->clf.message);
  HoverModel m{config.params, config.q_diag, config.r_diag, impl_->clf.gamma * impl_->clf.P};
  impl_->nlp = new HoverNlp(m, config.num_breakpoints, false);
  HoverNlp& nlp = *impl_->nlp;
  nlp.horizon_s = config.horizon_s;
  for (int i = 0; i < config.num_breakpoints; ++i) {
    nlp.lower(i * kNode + kNx) = config.fxb_min_n;
    nlp.upper(i * kNode + kNx) = config.fxb_max_n;
    nlp.lower(i * kNode + kNx + 1) = config.fzb_min_n;
    nlp.upper(i * kNode + kNx + 1) = config.fzb_max_n;
  }
}

HoverMpcCollocation::~HoverMpcCollocation() = default;

const planner::HoverClf& HoverMpcCollocation::clf() const { return impl_->clf; }

void HoverMpcCollocation::Reset() { impl_->has_previous = false; }

CollocationResult HoverMpcCollocation::Solve(double t_s, const model::StateVector& x0,
                                             const model::InputVector& u_prev_at_t0,
                                             const planner::HoverTarget& target) {
  Impl& s = *impl_;
  HoverNlp& nlp = *s.nlp;
  const planner::HoverMpcConfig& cfg = s.config;
  if (!std::isfinite(t_s) || !x0.allFinite() || !u_prev_at_t0.allFinite() ||
      !std::isfinite(target.x_m) || !std::isfinite(target.z_m)) {
    CollocationResult r;
    r.status = CollocationStatus::kFailed;
    r.message = "Solve(): non-finite time, state, input or target";
    return r;
  }
  const int n = nlp.num_nodes();
  model::StateVector x_rel = x0;
  x_rel(model::kX) -= target.x_m;
  x_rel(model::kZ) -= target.z_m;
  const double dt = t_s - s.t_prev_s;
  const bool warm = s.has_previous && dt >= 0.0 && dt < cfg.horizon_s;
  if (warm) {
    const double shift = dt / (cfg.horizon_s / (n - 1));
    nlp.w0 = ShiftBlocks(nlp.w, kNode, n, shift);
    for (int i = 0; i < n; ++i) {
      nlp.w0(i * kNode + model::kX) += s.target_prev.x_m - target.x_m;
      nlp.w0(i * kNode + model::kZ) += s.target_prev.z_m - target.z_m;
    }
    nlp.z_l0 = ShiftBlocks(nlp.z_l, kNode, n, shift);
    nlp.z_u0 = ShiftBlocks(nlp.z_u, kNode, n, shift);
    nlp.lambda0 = ShiftBlocks(nlp.lambda, kNx, n - 1, shift);
  } else {
    // States ramp from x0 to the target; theta at hover; inputs at hover.
    for (int i = 0; i < n; ++i) {
      const double a = 1.0 - static_cast<double>(i) / (n - 1);
      auto node = nlp.w0.segment<kNode>(i * kNode);
      node.setZero();
      node(model::kX) = a * x_rel(model::kX);
      node(model::kZ) = a * x_rel(model::kZ);
      node(model::kTheta) = model::kPi / 2;
      node(kNx) = cfg.params.mg_eff_n;
    }
  }
  // x(0) = x0 and (sec. 5.3) u(0) = u_prev, clamped into the box as NTG does.
  for (int i = 0; i < kNx; ++i) nlp.lower(i) = nlp.upper(i) = nlp.w0(i) = x_rel(i);
  if (cfg.tie_initial_input) {
    const double fx = std::clamp(u_prev_at_t0(0), cfg.fxb_min_n, cfg.fxb_max_n);
    const double fz = std::clamp(u_prev_at_t0(1), cfg.fzb_min_n, cfg.fzb_max_n);
    nlp.lower(kNx) = nlp.upper(kNx) = nlp.w0(kNx) = fx;
    nlp.lower(kNx + 1) = nlp.upper(kNx + 1) = nlp.w0(kNx + 1) = fz;
  }
  const internal::IpoptRun run = s.runner.Run(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(s.nlp)), warm);
  Eigen::VectorXd offset = Eigen::VectorXd::Zero(kNx);
  offset(model::kX) = target.x_m;
  offset(model::kZ) = target.z_m;
  CollocationResult r = internal::ResultFrom(run, nlp, offset);
  s.has_previous = r.ok();
  s.t_prev_s = t_s;
  s.target_prev = target;
  return r;
}

// ---------------------------------------------------------------------------------------
struct MinTimeCollocation::Impl {
  examples::MinTimeConfig config;
  internal::IpoptRunner runner;
  Ipopt::SmartPtr<MinTimeNlp> nlp;
  bool has_previous = false;
  Impl(const examples::MinTimeConfig& c, const CollocationOptions& o) : config(c), runner(o) {}
};

MinTimeCollocation::MinTimeCollocation(const examples::MinTimeConfig& config,
                                       const CollocationOptions& options) {
  const std::string err = config.Validate();
  if (!err.empty()) throw std::invalid_argument("MinTimeCollocation(): config." + err);
  impl_ = std::make_unique<Impl>(config, options);
  impl_->nlp = new MinTimeNlp(MinTimeModel{config.params}, config.num_breakpoints, true);
  MinTimeNlp& nlp = *impl_->nlp;
  const int n = config.num_breakpoints;
  for (int i = 0; i < n; ++i) {
    nlp.lower(i * kNode + kNx) = config.fxb_min_n;
    nlp.upper(i * kNode + kNx) = config.fxb_max_n;
    nlp.lower(i * kNode + kNx + 1) = config.fzb_min_n;
    nlp.upper(i * kNode + kNx + 1) = config.fzb_max_n;
  }
  nlp.lower(nlp.HorizonIndex()) = 1e-2;  // T [s]
  nlp.upper(nlp.HorizonIndex()) = 1e3;
  const model::StateVector x0 = model::DuctedFan::HoverState(config.x0_m, config.z0_m);
  for (int i = 0; i < kNx; ++i) nlp.lower(i) = nlp.upper(i) = x0(i);
  SetFinalPosition(config.xf_m, config.zf_m);
}

MinTimeCollocation::~MinTimeCollocation() = default;

void MinTimeCollocation::SetFinalPosition(double xf_m, double zf_m) {
  MinTimeNlp& nlp = *impl_->nlp;
  impl_->config.xf_m = xf_m;
  impl_->config.zf_m = zf_m;
  const model::StateVector xf = model::DuctedFan::HoverState(xf_m, zf_m);
  const int last = (nlp.num_nodes() - 1) * kNode;
  for (int i = 0; i < kNx; ++i) nlp.lower(last + i) = nlp.upper(last + i) = xf(i);
}

CollocationResult MinTimeCollocation::Solve(bool warm) {
  Impl& s = *impl_;
  MinTimeNlp& nlp = *s.nlp;
  const examples::MinTimeConfig& cfg = s.config;
  const int n = nlp.num_nodes();
  warm = warm && s.has_previous;
  if (warm) {
    nlp.StartFromLastSolution();
  } else {
    // Positions ramp from start to end over horizon_guess_s; theta at hover, hover inputs.
    const double tg = cfg.horizon_guess_s;
    for (int i = 0; i < n; ++i) {
      const double a = static_cast<double>(i) / (n - 1);
      auto node = nlp.w0.segment<kNode>(i * kNode);
      node.setZero();
      node(model::kX) = cfg.x0_m + a * (cfg.xf_m - cfg.x0_m);
      node(model::kZ) = cfg.z0_m + a * (cfg.zf_m - cfg.z0_m);
      node(model::kTheta) = model::kPi / 2;
      node(model::kXDot) = (cfg.xf_m - cfg.x0_m) / tg;
      node(model::kZDot) = (cfg.zf_m - cfg.z0_m) / tg;
      node(kNx) = cfg.params.mg_eff_n;
    }
    nlp.w0(nlp.HorizonIndex()) = tg;
  }
  // The end states are fixed by the bounds: start the guess on them.
  for (int i = 0; i < kNx; ++i) {
    nlp.w0(i) = nlp.lower(i);
    nlp.w0((n - 1) * kNode + i) = nlp.lower((n - 1) * kNode + i);
  }
  const internal::IpoptRun run = s.runner.Run(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(s.nlp)), warm);
  CollocationResult r = internal::ResultFrom(run, nlp, Eigen::VectorXd::Zero(kNx));
  s.has_previous = r.ok();
  return r;
}

}  // namespace harrier::collocation
