#include "sqp.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <utility>

namespace harrier::ntg {
namespace {

constexpr double kQpInf = std::numeric_limits<double>::infinity();

// Goldfarb-Idnani in the scaled variable y = L'x (H = LL'), where the objective is
// 1/2 |y|^2 + qt'y and constraint k has the normal m_k = L^-1 a_k. The active normals
// N = [m_k ...] (n x q) are factored N = Q [R; 0]; Q1 spans them, Q2 their complement.
class ActiveSet {
 public:
  ActiveSet(const Eigen::MatrixXd& m_eq, const Eigen::MatrixXd& m_in)
      : m_eq_(m_eq), m_in_(m_in), n_(static_cast<int>(m_eq.rows())) {}

  // Constraint ids: 0..m_eq-1 equalities, m_eq.. inequalities.
  const Eigen::VectorXd Normal(int id) const {
    const int n_eq = static_cast<int>(m_eq_.cols());
    return id < n_eq ? Eigen::VectorXd(m_eq_.col(id)) : Eigen::VectorXd(m_in_.col(id - n_eq));
  }
  bool IsEquality(int id) const { return id < m_eq_.cols(); }

  // Refactor for the ids in `ids`; returns the position of the first dependent column
  // (|R_ii| tiny), or -1.
  int Factor(const std::vector<int>& ids) {
    ids_ = ids;
    const int q = static_cast<int>(ids.size());
    if (q == 0) {
      q_ = Eigen::MatrixXd::Identity(n_, n_);
      r_.resize(0, 0);
      return -1;
    }
    if (q > n_) return n_;
    Eigen::MatrixXd n_mat(n_, q);
    for (int c = 0; c < q; ++c) n_mat.col(c) = Normal(ids[c]);
    qr_.compute(n_mat);
    q_ = qr_.householderQ() * Eigen::MatrixXd::Identity(n_, n_);
    r_ = qr_.matrixQR().topRows(q).triangularView<Eigen::Upper>();
    double scale = 0.0;
    for (int c = 0; c < q; ++c) scale = std::max(scale, n_mat.col(c).norm());
    for (int c = 0; c < q; ++c) {
      if (std::abs(r_(c, c)) <= 1e-10 * std::max(scale, 1e-300)) return c;
    }
    return -1;
  }

  int Size() const { return static_cast<int>(ids_.size()); }
  const std::vector<int>& ids() const { return ids_; }
  /// The factorisation of `other` (over the same normals), whose Factor() returned `dep`.
  int Adopt(const ActiveSet& other, int dep) {
    ids_ = other.ids_;
    q_ = other.q_;
    r_ = other.r_;
    return dep;
  }

  // z = Q2 Q2' m (primal direction), r = R^-1 Q1' m (dual direction).
  void Directions(const Eigen::VectorXd& m, Eigen::VectorXd* z, Eigen::VectorXd* r) const {
    const int q = Size();
    const Eigen::VectorXd qt_m = q_.transpose() * m;
    *z = q_.rightCols(n_ - q) * qt_m.tail(n_ - q);
    if (q > 0) {
      *r = r_.triangularView<Eigen::Upper>().solve(qt_m.head(q));
    } else {
      r->resize(0);
    }
  }

  // Minimiser of 1/2|y|^2 + qt'y on the active constraints N'y = b, multipliers u.
  void SolveEqp(const Eigen::VectorXd& qt, const Eigen::VectorXd& b, Eigen::VectorXd* y,
                Eigen::VectorXd* u) const {
    const int q = Size();
    if (q == 0) {
      *y = -qt;
      u->resize(0);
      return;
    }
    const Eigen::VectorXd w = r_.transpose().triangularView<Eigen::Lower>().solve(b);  // R^-T b
    const Eigen::VectorXd q1t = q_.leftCols(q).transpose() * qt;
    *y = q_.leftCols(q) * w - q_.rightCols(n_ - q) * (q_.rightCols(n_ - q).transpose() * qt);
    *u = r_.triangularView<Eigen::Upper>().solve(w + q1t);
  }

 private:
  const Eigen::MatrixXd& m_eq_;
  const Eigen::MatrixXd& m_in_;
  int n_;
  std::vector<int> ids_;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr_;
  Eigen::MatrixXd q_, r_;
};

// The dual active-set iterations of SolveDenseQp on the scaled problem (m_k, qt), in
// constraint ids (ActiveSet). The working set is kept dual feasible: u >= 0 on every
// active inequality.
class DualActiveSet {
 public:
  DualActiveSet(const Eigen::MatrixXd& m_eq, const Eigen::MatrixXd& m_in, const Eigen::VectorXd& qt,
                const Eigen::VectorXd& b_eq, const Eigen::VectorXd& b_in, std::vector<char> ignored)
      : m_in_(m_in), qt_(qt), b_eq_(b_eq), b_in_(b_in), n_eq_(static_cast<int>(m_eq.cols())),
        n_in_(static_cast<int>(m_in.cols())), ignored_(std::move(ignored)), set_(m_eq, m_in),
        is_active_(n_in_, 0) {}

  /// The start ids of `warm` (Start()'s first working set) for these normals and rows to
  /// skip; for a factorisation computed ahead (PrepareDenseQp).
  static std::vector<int> StartIds(int n_eq, int n_in, const std::vector<char>& ignored,
                                   const std::vector<int>& warm) {
    std::vector<int> ids;
    std::vector<char> seen(n_in, 0);
    for (int k = 0; k < n_eq; ++k) ids.push_back(k);
    for (int k : warm) {
      if (k >= 0 && k < n_in && !seen[k] && !ignored[k]) {
        ids.push_back(n_eq + k);
        seen[k] = 1;
      }
    }
    return ids;
  }
  /// A factorisation of the start ids computed ahead, used by Start()'s first Factor().
  void UseStartFactor(const ActiveSet* set, int dep) {
    start_factor_ = set;
    start_dep_ = dep;
  }

  // Start: every equality plus the warm-start inequalities; drop dependent columns and
  // inequalities with negative multipliers until the start is dual feasible.
  void Start(const std::vector<int>& warm) {
    for (int k = 0; k < n_eq_; ++k) ids_.push_back(k);
    for (int k : warm) {
      if (k >= 0 && k < n_in_ && !is_active_[k] && !ignored_[k]) {
        ids_.push_back(n_eq_ + k);
        is_active_[k] = 1;
      }
    }
    for (int guard = 0; guard < n_eq_ + n_in_ + 2; ++guard) {
      const bool cached = guard == 0 && start_factor_ != nullptr && start_factor_->ids() == ids_;
      const int dep = cached ? set_.Adopt(*start_factor_, start_dep_) : set_.Factor(ids_);
      if (dep >= 0) {
        if (set_.IsEquality(ids_[dep])) dependent_eq_.push_back(ids_[dep]);
        if (!set_.IsEquality(ids_[dep])) is_active_[ids_[dep] - n_eq_] = 0;
        ids_.erase(ids_.begin() + dep);
        continue;
      }
      Eigen::VectorXd b(ids_.size());
      for (size_t c = 0; c < ids_.size(); ++c) b(c) = Rhs(ids_[c]);
      set_.SolveEqp(qt_, b, &y_, &u_);
      int worst = -1;
      double worst_u = 0.0;
      for (size_t c = 0; c < ids_.size(); ++c) {
        if (!set_.IsEquality(ids_[c]) && u_(c) < worst_u) {
          worst_u = u_(c);
          worst = static_cast<int>(c);
        }
      }
      if (worst < 0) break;
      is_active_[ids_[worst] - n_eq_] = 0;
      ids_.erase(ids_.begin() + worst);
    }
  }

  // The inactive inequality with the most negative scaled slack, or -1 when y is feasible.
  int MostViolated() const {
    int p = -1;
    double s_p = 0.0;
    for (int k = 0; k < n_in_; ++k) {
      if (is_active_[k] || ignored_[k]) continue;
      const double mk = m_in_.col(k).norm();
      const double s = m_in_.col(k).dot(y_) - b_in_(k);
      if (s < -1e-12 * (1.0 + std::abs(b_in_(k))) && s / std::max(mk, 1e-300) < s_p) {
        s_p = s / std::max(mk, 1e-300);
        p = k;
      }
    }
    return p;
  }

  // Adds inequality p, with partial (dual) steps that drop active inequalities whose
  // multiplier reaches zero. False when the QP is infeasible (or the factorisation fails).
  bool Add(int p) {
    const int n = static_cast<int>(m_in_.rows());
    const Eigen::VectorXd m_p = m_in_.col(p);
    double u_p = 0.0;
    double s_p = m_p.dot(y_) - b_in_(p);
    Eigen::VectorXd z, r;
    for (int inner = 0; inner <= n + n_eq_ + 1; ++inner) {
      set_.Directions(m_p, &z, &r);
      double t1 = kQpInf;
      int drop = -1;
      for (int c = 0; c < set_.Size(); ++c) {
        if (set_.IsEquality(ids_[c]) || !(r(c) > 1e-14)) continue;
        const double t = u_(c) / r(c);
        if (t < t1) {
          t1 = t;
          drop = c;
        }
      }
      const double zz = z.dot(m_p);
      const double t2 = zz > 1e-20 * std::max(1.0, m_p.squaredNorm()) ? -s_p / zz : kQpInf;
      const double t = std::min(t1, t2);
      if (!std::isfinite(t)) {  // infeasible
        HARRIER_SQP_TRACE("QP infeasible: row %d s %.3g |m| %.3g active %d\n", p, s_p, m_p.norm(), set_.Size());
        return false;
      }
      if (set_.Size() > 0) u_ -= t * r;
      u_p += t;
      if (std::isfinite(t2)) {
        y_ += t * z;
        s_p = m_p.dot(y_) - b_in_(p);
      }
      if (t2 <= t1) {
        ids_.push_back(n_eq_ + p);
        is_active_[p] = 1;
        u_.conservativeResize(u_.size() + 1);
        u_(u_.size() - 1) = u_p;
        return set_.Factor(ids_) < 0;  // >= 0 cannot happen in exact arithmetic
      }
      is_active_[ids_[drop] - n_eq_] = 0;
      ids_.erase(ids_.begin() + drop);
      for (int c = drop; c + 1 < u_.size(); ++c) u_(c) = u_(c + 1);
      u_.conservativeResize(u_.size() - 1);
      if (set_.Factor(ids_) >= 0) return false;
    }
    return false;
  }

  // The equalities dropped as dependent hold at y (else the equalities are inconsistent).
  bool DependentEqualitiesHold() const {
    for (int id : dependent_eq_) {
      if (std::abs(set_.Normal(id).dot(y_) - Rhs(id)) > 1e-9 * (1.0 + std::abs(Rhs(id)))) return false;
    }
    return true;
  }

  const Eigen::VectorXd& y() const { return y_; }
  const Eigen::VectorXd& u() const { return u_; }
  const std::vector<int>& ids() const { return ids_; }

 private:
  double Rhs(int id) const { return id < n_eq_ ? b_eq_(id) : b_in_(id - n_eq_); }

  const Eigen::MatrixXd& m_in_;
  const Eigen::VectorXd& qt_;
  const Eigen::VectorXd& b_eq_;
  const Eigen::VectorXd& b_in_;
  const int n_eq_, n_in_;
  const std::vector<char> ignored_;
  ActiveSet set_;
  std::vector<int> ids_;
  std::vector<char> is_active_;
  std::vector<int> dependent_eq_;  // redundant equalities, checked at the end
  Eigen::VectorXd y_, u_;
  const ActiveSet* start_factor_ = nullptr;
  int start_dep_ = -1;
};

}  // namespace

struct PreparedDenseQp::Impl {
  Eigen::LLT<Eigen::MatrixXd> llt;
  Eigen::MatrixXd m_eq, m_in;   // L^-1 A_eq', L^-1 A_in'
  Eigen::VectorXd a_in_norm2;   // |a_k|^2 per inequality row
  std::unique_ptr<ActiveSet> start;  // the warm start's factorisation (may be null)
  std::vector<int> warm;
  int start_dep = -1;
};

PreparedDenseQp::PreparedDenseQp() = default;
PreparedDenseQp::~PreparedDenseQp() = default;
PreparedDenseQp::PreparedDenseQp(PreparedDenseQp&&) noexcept = default;
PreparedDenseQp& PreparedDenseQp::operator=(PreparedDenseQp&&) noexcept = default;

bool PreparedDenseQp::Prepare(const Eigen::MatrixXd& h, const Eigen::MatrixXd& a_eq,
                              const Eigen::MatrixXd& a_in, const std::vector<int>* warm) {
  if (!impl_) impl_ = std::make_unique<Impl>();
  Impl& p = *impl_;
  p.start.reset();
  p.llt.compute(h);
  ok_ = p.llt.info() == Eigen::Success;
  if (!ok_) return false;
  const int n = static_cast<int>(h.rows());
  const auto l = p.llt.matrixL();
  p.m_eq = a_eq.rows() ? Eigen::MatrixXd(l.solve(a_eq.transpose())) : Eigen::MatrixXd(n, 0);
  p.m_in = a_in.rows() ? Eigen::MatrixXd(l.solve(a_in.transpose())) : Eigen::MatrixXd(n, 0);
  p.a_in_norm2 = a_in.rowwise().squaredNorm();
  if (warm != nullptr) {
    // The rows to skip depend on |q| (SolvePrepared): factor the start for the rows with a
    // clearly non-vanishing normal; a start that differs is factored then.
    std::vector<char> ignored(a_in.rows(), 0);
    for (int k = 0; k < a_in.rows(); ++k) ignored[k] = p.a_in_norm2(k) <= 1e-24 ? 1 : 0;
    p.warm = *warm;
    p.start = std::make_unique<ActiveSet>(p.m_eq, p.m_in);
    p.start_dep = p.start->Factor(
        DualActiveSet::StartIds(static_cast<int>(a_eq.rows()), static_cast<int>(a_in.rows()), ignored, *warm));
  }
  return true;
}

DenseQpResult PreparedDenseQp::Solve(const Eigen::VectorXd& q, const Eigen::VectorXd& b_eq,
                                     const Eigen::VectorXd& b_in, std::vector<int>* active_in,
                                     std::chrono::steady_clock::time_point deadline) const {
  DenseQpResult out;
  if (!ok_ || !impl_) return out;
  const Impl& p = *impl_;
  const int n_eq = static_cast<int>(p.m_eq.cols());
  const int n_in = static_cast<int>(p.m_in.cols());
  const Eigen::VectorXd qt = p.llt.matrixL().solve(q);

  // Rows whose normal vanishes (e.g. an input bound at t = 0 fixed by the initial-input
  // tie) cannot be changed by x: skip them (the caller sees their violation).
  std::vector<char> ignored(n_in, 0);
  for (int k = 0; k < n_in; ++k) {
    ignored[k] = p.a_in_norm2(k) <= 1e-24 * (1.0 + q.squaredNorm()) ? 1 : 0;
  }
  DualActiveSet set(p.m_eq, p.m_in, qt, b_eq, b_in, std::move(ignored));
  if (p.start && *active_in == p.warm) set.UseStartFactor(p.start.get(), p.start_dep);
  set.Start(*active_in);
  // Main loop: add the most violated inequality until none is.
  const int n = static_cast<int>(p.m_eq.rows());
  const int max_iterations = 4 * (n + n_in) + 10;
  for (out.iterations = 0; out.iterations < max_iterations; ++out.iterations) {
    const int k = set.MostViolated();
    if (k < 0) break;
    if (std::chrono::steady_clock::now() > deadline) {
      out.timed_out = true;
      return out;
    }
    if (!set.Add(k)) return out;
  }
  if (out.iterations >= max_iterations || !set.DependentEqualitiesHold()) return out;

  out.x = p.llt.matrixU().solve(set.y());
  out.u_eq = Eigen::VectorXd::Zero(n_eq);
  out.u_in = Eigen::VectorXd::Zero(n_in);
  active_in->clear();
  const std::vector<int>& ids = set.ids();
  for (size_t c = 0; c < ids.size(); ++c) {
    if (ids[c] < n_eq) {
      out.u_eq(ids[c]) = set.u()(c);
    } else {
      out.u_in(ids[c] - n_eq) = set.u()(c);
      active_in->push_back(ids[c] - n_eq);
    }
  }
  out.ok = out.x.allFinite();
  return out;
}

DenseQpResult SolveDenseQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                           const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                           const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                           std::vector<int>* active_in,
                           std::chrono::steady_clock::time_point deadline) {
  PreparedDenseQp qp;
  if (!qp.Prepare(h, a_eq, a_in, nullptr)) return DenseQpResult{};
  return qp.Solve(q, b_eq, b_in, active_in, deadline);
}

DenseQpResult SolveElasticQp(const Eigen::MatrixXd& h, const Eigen::VectorXd& q,
                             const Eigen::MatrixXd& a_eq, const Eigen::VectorXd& b_eq,
                             const Eigen::MatrixXd& a_in, const Eigen::VectorXd& b_in,
                             double penalty, std::vector<int>* active_in,
                             std::chrono::steady_clock::time_point deadline) {
  const int n = static_cast<int>(h.rows());
  const int n_eq = static_cast<int>(a_eq.rows());
  const int n_in = static_cast<int>(a_in.rows());
  // A slack per row (l1) while the rows are few; else one slack for every row (l-infinity):
  // n + n_in variables with the deployed bounds at 3 points between breakpoints were 394,
  // 0.5-1.2 s per QP. (One slack on the library's problems lost the T = 3 s stored chain a
  // state to the AL fallback: docs/ntg.md.)
  const bool per_row = n_in <= 2 * n;
  const int ns = per_row ? n_in : 1;  // slacks
  const int ne = n + ns;
  Eigen::MatrixXd he = Eigen::MatrixXd::Zero(ne, ne);
  he.topLeftCorner(n, n) = h;
  he.bottomRightCorner(ns, ns).diagonal().setConstant(1e-8 * penalty);
  Eigen::VectorXd qe(ne);
  qe << q, Eigen::VectorXd::Constant(ns, penalty);
  Eigen::MatrixXd ae_eq = Eigen::MatrixXd::Zero(n_eq, ne);
  ae_eq.leftCols(n) = a_eq;
  Eigen::MatrixXd ae_in = Eigen::MatrixXd::Zero(n_in + ns, ne);
  ae_in.topLeftCorner(n_in, n) = a_in;
  if (per_row) {
    ae_in.topRightCorner(n_in, n_in).setIdentity();
  } else {
    ae_in.block(0, n, n_in, 1).setOnes();
  }
  ae_in.bottomRightCorner(ns, ns).setIdentity();  // s >= 0
  Eigen::VectorXd be_in = Eigen::VectorXd::Zero(n_in + ns);
  be_in.head(n_in) = b_in;
  std::vector<int> active;
  for (int k = 0; k < ns; ++k) active.push_back(n_in + k);  // start with every s = 0
  DenseQpResult r = SolveDenseQp(he, qe, ae_eq, b_eq, ae_in, be_in, &active, deadline);
  DenseQpResult out;
  out.iterations = r.iterations;
  out.timed_out = r.timed_out;
  if (!r.ok) return out;
  out.x = r.x.head(n);
  out.u_eq = r.u_eq;
  out.u_in = r.u_in.head(n_in);
  // The linearised rows' l1 violation at the step (what the merit's prediction needs).
  out.slack_l1 = per_row ? r.x.tail(n_in).cwiseMax(0.0).sum() : (b_in - a_in * out.x).cwiseMax(0.0).sum();
  out.ok = true;
  active_in->clear();
  for (int k : active) {
    if (k < n_in) active_in->push_back(k);
  }
  return out;
}

}  // namespace harrier::ntg
