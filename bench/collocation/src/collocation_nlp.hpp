#pragma once
// The collocation transcription of collocation.hpp as an IPOPT TNLP, generic over a model
//
//   struct Model {
//     static constexpr int kNx, kNu, kNumFinal;
//     template <typename T> void Dynamics(const T* x, const T* u, T* x_dot) const;
//     template <typename T> T StageCost(const T* x, const T* u) const;          // L
//     template <typename T> T TerminalCost(const T* x, const T& horizon) const; // phi(x_N, T)
//     template <typename T> void FinalConstraint(const T* x, const T& horizon, T* g) const;
//   };
//
// Everything is a sum of interval terms of the local vector
//   v = (x_k, u_k, x_{k+1}, u_{k+1}, T)   (kLocal = 2 (nx + nu) + 1 values)
// whose indices in w are contiguous (plus T, the last variable when the time is free), so one
// local function gives the defects, the objective share h/2 (L_k + L_{k+1}) and, on the last
// interval, the terminal cost and final constraints. Values and first derivatives: one
// Jet pass per new x (cached for eval_f/grad_f/g/jac_g); Hessian of the Lagrangian: node
// terms in SecondOrderJet<kNode>, composed for the midpoint (eval_h), accumulated into the
// lower triangle.
#include <ceres/jet.h>

#include <Eigen/Core>
#include <IpTNLP.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "collocation_second_order.hpp"

namespace harrier::collocation::internal {

constexpr double kIpoptInf = 1e19;  // IPOPT's default nlp_{lower,upper}_bound_inf

template <typename Model>
class CollocationNlp final : public Ipopt::TNLP {
 public:
  static constexpr int kNx = Model::kNx;
  static constexpr int kNu = Model::kNu;
  static constexpr int kNode = kNx + kNu;
  static constexpr int kNf = Model::kNumFinal;
  static constexpr int kLocal = 2 * kNode + 1;
  using Ipopt::TNLP::IndexStyleEnum;
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;

  CollocationNlp(Model model, int num_nodes, bool free_time)
      : model_(std::move(model)), num_nodes_(num_nodes), free_time_(free_time) {
    const int n = NumVariables();
    lower = Eigen::VectorXd::Constant(n, -kIpoptInf);
    upper = Eigen::VectorXd::Constant(n, kIpoptInf);
    final_lower = Eigen::VectorXd::Zero(kNf);
    final_upper = Eigen::VectorXd::Zero(kNf);
    w0 = Eigen::VectorXd::Zero(n);
    z_l0 = z_u0 = Eigen::VectorXd::Zero(n);
    lambda0 = Eigen::VectorXd::Zero(NumConstraints());
    BuildHessianStructure();
  }

  Model& model() { return model_; }
  int num_nodes() const { return num_nodes_; }
  bool free_time() const { return free_time_; }
  int NumVariables() const { return num_nodes_ * kNode + (free_time_ ? 1 : 0); }
  int NumConstraints() const { return (num_nodes_ - 1) * kNx + kNf; }
  int HorizonIndex() const { return num_nodes_ * kNode; }
  double Horizon(const double* w) const { return free_time_ ? w[HorizonIndex()] : horizon_s; }

  // Problem data, set by the owner before each solve.
  double horizon_s = 1.0;                // fixed T (a free T starts at w0's last entry)
  Eigen::VectorXd lower, upper;          // variable bounds (+-kIpoptInf: none)
  Eigen::VectorXd final_lower, final_upper;
  Eigen::VectorXd w0, z_l0, z_u0, lambda0;  // starting point (duals used on warm starts)
  /// The last solution (primal and dual) as the next starting point: a warm start.
  void StartFromLastSolution() {
    w0 = w;
    z_l0 = z_l;
    z_u0 = z_u;
    lambda0 = lambda;
  }
  // Solution (finalize_solution).
  Eigen::VectorXd w, z_l, z_u, lambda;
  double objective = 0.0;
  double max_violation = 0.0;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = NumVariables();
    m = NumConstraints();
    nnz_jac_g = m * (2 * kNode + (free_time_ ? 1 : 0));
    nnz_h_lag = static_cast<Index>(hess_rows_.size());
    index_style = Ipopt::TNLP::C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::max(lower(i), -kIpoptInf);
      x_u[i] = std::min(upper(i), kIpoptInf);
    }
    const int nd = (num_nodes_ - 1) * kNx;
    for (Index r = 0; r < nd; ++r) g_l[r] = g_u[r] = 0.0;
    for (int j = 0; j < kNf; ++j) {
      g_l[nd + j] = std::max(final_lower(j), -kIpoptInf);
      g_u[nd + j] = std::min(final_upper(j), kIpoptInf);
    }
    (void)m;
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda_out) override {
    cache_valid_ = false;  // a new solve: the problem data may have changed
    if (init_x) Eigen::Map<Eigen::VectorXd>(x, n) = w0;
    if (init_z) {
      Eigen::Map<Eigen::VectorXd>(z_L, n) = z_l0;
      Eigen::Map<Eigen::VectorXd>(z_U, n) = z_u0;
    }
    if (init_lambda) Eigen::Map<Eigen::VectorXd>(lambda_out, m) = lambda0;
    return true;
  }

  bool eval_f(Index n, const Number* x, bool new_x, Number& obj_value) override {
    if (!Update(n, x, new_x)) return false;
    obj_value = f_;
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override {
    if (!Update(n, x, new_x)) return false;
    Eigen::Map<Eigen::VectorXd>(grad_f, n) = grad_;
    return true;
  }
  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (!Update(n, x, new_x)) return false;
    Eigen::Map<Eigen::VectorXd>(g, m) = g_;
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool new_x, Index m, Index /*nele_jac*/, Index* i_row,
                  Index* j_col, Number* values) override {
    const int cols = 2 * kNode + (free_time_ ? 1 : 0);
    if (values == nullptr) {
      Index e = 0;
      for (Index r = 0; r < m; ++r) {
        const int k = std::min(static_cast<int>(r) / kNx, num_nodes_ - 2);
        for (int a = 0; a < cols; ++a, ++e) {
          i_row[e] = r;
          j_col[e] = GlobalIndex(k, a < 2 * kNode ? a : 2 * kNode);
        }
      }
      return true;
    }
    if (!Update(n, x, new_x)) return false;
    Eigen::Map<Eigen::VectorXd>(values, m * cols) = jac_;
    return true;
  }

  bool eval_h(Index n, const Number* x, bool /*new_x*/, Number obj_factor, Index /*m*/,
              const Number* lambda_in, bool /*new_lambda*/, Index nele_hess, Index* i_row,
              Index* j_col, Number* values) override {
    if (values == nullptr) {
      for (Index e = 0; e < nele_hess; ++e) {
        i_row[e] = hess_rows_[e];
        j_col[e] = hess_cols_[e];
      }
      return true;
    }
    // Structured second-order pass (the one-pass SecondOrderJet<kLocal> over Local() did
    // the same sums with every operation on a kLocal x kLocal Hessian, 40 % of a comparator
    // iteration). f and L at a node depend on that node's kNode values only, so they are
    // expanded in SecondOrderJet<kNode>, once per node; f at the midpoint y(v) is expanded
    // in y and composed with y's expansion in v (Compose). x_{k+1} - x_k is linear and adds
    // nothing. Only the terminal terms use the full local expansion, on the last interval.
    using HN = SecondOrderJet<kNode>;
    using HL = SecondOrderJet<kLocal>;
    std::fill(values, values + nele_hess, 0.0);
    const double horizon = Horizon(x);
    const double h_value = horizon / static_cast<double>(num_nodes_ - 1);
    const HL h_free = HL(horizon, 2 * kNode) / static_cast<double>(num_nodes_ - 1);
    auto times_h = [&](const HL& g) { return free_time_ ? h_free * g : g * h_value; };
    node_f_.resize(static_cast<size_t>(num_nodes_));
    node_l_.resize(static_cast<size_t>(num_nodes_));
    for (int k = 0; k < num_nodes_; ++k) {
      std::array<HN, kNode> z;
      for (int a = 0; a < kNode; ++a) z[a] = HN(x[k * kNode + a], a);
      model_.Dynamics(z.data(), z.data() + kNx, node_f_[k].data());
      node_l_[k] = model_.StageCost(z.data(), z.data() + kNx);
    }
    for (int k = 0; k + 1 < num_nodes_; ++k) {
      const double* lambda = lambda_in + k * kNx;
      const std::array<HN, kNx>& f0 = node_f_[k];
      const std::array<HN, kNx>& f1 = node_f_[k + 1];
      // Midpoint y = ((x0 + x1)/2 + h (f0 - f1)/8, (u0 + u1)/2) in the local variables.
      std::array<HL, kNode> y;
      for (int i = 0; i < kNode; ++i) {
        y[i] = HL(0.5 * (x[k * kNode + i] + x[(k + 1) * kNode + i]));
        y[i].v(i) = y[i].v(kNode + i) = 0.5;
        if (i < kNx) y[i] += times_h(Lift(f0[i], 0) - Lift(f1[i], 1)) / 8.0;
      }
      std::array<HN, kNode> ym;
      for (int a = 0; a < kNode; ++a) ym[a] = HN(y[a].a, a);
      std::array<HN, kNx> fc;
      model_.Dynamics(ym.data(), ym.data() + kNx, fc.data());
      // Lagrangian share: -h/6 lambda'(f0 + 4 fc + f1) + obj_factor h/2 (L0 + L1).
      HN l0 = node_l_[k] * (0.5 * obj_factor), l1 = node_l_[k + 1] * (0.5 * obj_factor);
      HN lc = HN(0.0);
      for (int i = 0; i < kNx; ++i) {
        l0 += f0[i] * (-lambda[i] / 6.0);
        l1 += f1[i] * (-lambda[i] / 6.0);
        lc += fc[i] * (-4.0 * lambda[i] / 6.0);
      }
      HL s = times_h(Lift(l0, 0) + Lift(l1, 1) + Compose(lc, y));
      if (k + 2 == num_nodes_) {
        std::array<HL, kLocal> v;
        for (int a = 0; a < 2 * kNode; ++a) v[a] = HL(x[k * kNode + a], a);
        v[2 * kNode] = HL(horizon, 2 * kNode);
        std::array<HL, kNf> fin;
        s += model_.TerminalCost(v.data() + kNode, v[2 * kNode]) * obj_factor;
        model_.FinalConstraint(v.data() + kNode, v[2 * kNode], fin.data());
        for (int j = 0; j < kNf; ++j) s += fin[j] * lambda_in[(num_nodes_ - 1) * kNx + j];
      }
      const int* table = &hess_table_[static_cast<size_t>(k) * kLocal * kLocal];
      for (int a = 0; a < kLocal; ++a) {
        for (int b = 0; b <= a; ++b) {
          const int e = table[a * kLocal + b];
          if (e >= 0) values[e] += s.h(a, b);
        }
      }
    }
    (void)n;
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn /*status*/, Index n, const Number* x,
                         const Number* z_L, const Number* z_U, Index m, const Number* g,
                         const Number* lambda_in, Number obj_value,
                         const Ipopt::IpoptData* /*ip_data*/,
                         Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    w = Eigen::Map<const Eigen::VectorXd>(x, n);
    z_l = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    z_u = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    lambda = Eigen::Map<const Eigen::VectorXd>(lambda_in, m);
    objective = obj_value;
    double viol = 0.0;
    const int nd = (num_nodes_ - 1) * kNx;
    for (int r = 0; r < m; ++r) {
      const double lo = r < nd ? 0.0 : final_lower(r - nd);
      const double hi = r < nd ? 0.0 : final_upper(r - nd);
      viol = std::max({viol, lo - g[r], g[r] - hi});
    }
    for (int i = 0; i < n; ++i) viol = std::max({viol, lower(i) - x[i], x[i] - upper(i)});
    max_violation = viol;
  }

 private:
  // Index in w of local entry a of interval k (a = 2 kNode is T); -1 for a fixed T.
  int GlobalIndex(int k, int a) const {
    if (a < 2 * kNode) return k * kNode + a;
    return free_time_ ? HorizonIndex() : -1;
  }

  void BuildHessianStructure() {
    std::map<std::pair<int, int>, int> entries;
    const int intervals = num_nodes_ - 1;
    for (int k = 0; k < intervals; ++k) {
      for (int a = 0; a < kLocal; ++a) {
        for (int b = 0; b <= a; ++b) {
          const int ga = GlobalIndex(k, a);
          const int gb = GlobalIndex(k, b);
          if (ga >= 0 && gb >= 0) entries.emplace(std::make_pair(ga, gb), 0);
        }
      }
    }
    int e = 0;
    for (auto& [rc, idx] : entries) {
      idx = e++;
      hess_rows_.push_back(rc.first);
      hess_cols_.push_back(rc.second);
    }
    hess_table_.assign(static_cast<size_t>(intervals) * kLocal * kLocal, -1);
    for (int k = 0; k < intervals; ++k) {
      for (int a = 0; a < kLocal; ++a) {
        for (int b = 0; b <= a; ++b) {
          const int ga = GlobalIndex(k, a);
          const int gb = GlobalIndex(k, b);
          if (ga >= 0 && gb >= 0) {
            hess_table_[(static_cast<size_t>(k) * kLocal + a) * kLocal + b] = entries.at({ga, gb});
          }
        }
      }
    }
  }

  // g, expanded in the kNode values of node `node` (0 or 1), in the local variables.
  static SecondOrderJet<kLocal> Lift(const SecondOrderJet<kNode>& g, int node) {
    SecondOrderJet<kLocal> r(g.a);
    r.v.template segment<kNode>(node * kNode) = g.v;
    r.h.template block<kNode, kNode>(node * kNode, node * kNode) = g.h;
    return r;
  }
  // phi(y(v)) from phi expanded in y and each y_a expanded in v (the chain rule):
  //   d phi = J' dphi/dy,  d2 phi = J' (d2phi/dy2) J + sum_a dphi/dy_a d2 y_a,  J = dy/dv.
  static SecondOrderJet<kLocal> Compose(const SecondOrderJet<kNode>& phi,
                                        const std::array<SecondOrderJet<kLocal>, kNode>& y) {
    Eigen::Matrix<double, kNode, kLocal> jac;
    for (int a = 0; a < kNode; ++a) jac.row(a) = y[a].v.transpose();
    SecondOrderJet<kLocal> r(phi.a);
    r.v.noalias() = jac.transpose() * phi.v;
    r.h.noalias() = jac.transpose() * (phi.h * jac);
    for (int a = 0; a < kNode; ++a) r.h += phi.v(a) * y[a].h;
    return r;
  }

  template <typename T>
  bool Local(const T* v, bool last, T* defect, T* objective_out, T* final_values) const {
    const T& horizon = v[2 * kNode];
    const T h = horizon / static_cast<double>(num_nodes_ - 1);
    const T* x0 = v;
    const T* u0 = v + kNx;
    const T* x1 = v + kNode;
    const T* u1 = v + kNode + kNx;
    T f0[kNx], f1[kNx], fc[kNx], xc[kNx], uc[kNu];
    model_.Dynamics(x0, u0, f0);
    model_.Dynamics(x1, u1, f1);
    for (int i = 0; i < kNx; ++i) xc[i] = 0.5 * (x0[i] + x1[i]) + h * (f0[i] - f1[i]) / 8.0;
    for (int j = 0; j < kNu; ++j) uc[j] = 0.5 * (u0[j] + u1[j]);
    model_.Dynamics(xc, uc, fc);
    for (int i = 0; i < kNx; ++i) defect[i] = x1[i] - x0[i] - h / 6.0 * (f0[i] + 4.0 * fc[i] + f1[i]);
    *objective_out = 0.5 * h * (model_.StageCost(x0, u0) + model_.StageCost(x1, u1));
    if (last) {
      *objective_out += model_.TerminalCost(x1, horizon);
      model_.FinalConstraint(x1, horizon, final_values);
    }
    return true;
  }

  // One Jet pass: objective, gradient, constraints and Jacobian at x.
  bool Update(Index n, const Number* x, bool new_x) {
    if (!new_x && cache_valid_) return true;
    using J = ceres::Jet<double, kLocal>;
    const int cols = 2 * kNode + (free_time_ ? 1 : 0);
    f_ = 0.0;
    grad_.setZero(n);
    g_.resize(NumConstraints());
    jac_.resize(static_cast<Eigen::Index>(NumConstraints()) * cols);
    std::array<J, kLocal> v;
    for (int k = 0; k + 1 < num_nodes_; ++k) {
      const bool last = k + 2 == num_nodes_;
      for (int a = 0; a < 2 * kNode; ++a) v[a] = J(x[k * kNode + a], a);
      v[2 * kNode] = J(Horizon(x), 2 * kNode);
      std::array<J, kNx> defect;
      std::array<J, kNf> fin;
      J obj;
      if (!Local(v.data(), last, defect.data(), &obj, fin.data())) return false;
      if (!std::isfinite(obj.a)) return false;
      f_ += obj.a;
      for (int a = 0; a < cols; ++a) grad_(GlobalIndex(k, a < 2 * kNode ? a : 2 * kNode)) += obj.v(a < 2 * kNode ? a : 2 * kNode);
      auto put_row = [&](int r, const J& value) {
        g_(r) = value.a;
        for (int a = 0; a < cols; ++a) {
          jac_(static_cast<Eigen::Index>(r) * cols + a) = value.v(a < 2 * kNode ? a : 2 * kNode);
        }
      };
      for (int i = 0; i < kNx; ++i) put_row(k * kNx + i, defect[i]);
      if (last) {
        for (int j = 0; j < kNf; ++j) put_row((num_nodes_ - 1) * kNx + j, fin[j]);
      }
    }
    cache_valid_ = g_.allFinite() && jac_.allFinite();
    return cache_valid_;
  }

  Model model_;
  int num_nodes_;
  bool free_time_;
  bool cache_valid_ = false;
  double f_ = 0.0;
  Eigen::VectorXd grad_, g_, jac_;
  std::vector<Index> hess_rows_, hess_cols_;
  std::vector<int> hess_table_;  // per interval, kLocal x kLocal -> entry (or -1)
  // eval_h's node expansions of f and L, kept to reuse their memory.
  std::vector<std::array<SecondOrderJet<kNode>, kNx>> node_f_;
  std::vector<SecondOrderJet<kNode>> node_l_;
};

}  // namespace harrier::collocation::internal
