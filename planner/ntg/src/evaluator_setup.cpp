// The evaluator's construction: the transcription of the problem over the spline
// coefficients (evaluation points, variables, bases, residual rows), the probes of its
// structure (which coefficients reach a point, which flat entries a function is nonlinear
// in) and the scratch the evaluation works in.
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <utility>

#include "evaluator.hpp"

namespace harrier::ntg {

NtgEvaluator::NtgEvaluator(OcpProblem problem) : problem_(std::move(problem)) {
  num_outputs_ = static_cast<int>(problem_.outputs.size());
  num_flat_ = problem_.NumFlat();
  fixed_horizon_s_ = problem_.horizon_s;
  const std::vector<bool> is_breakpoint = LayOutPoints();
  int var = 0;
  for (int j = 0; j < num_outputs_; ++j) LayOutOutput(j, &var);
  num_variables_ = var + (problem_.free_final_time ? 1 : 0);
  TabulateBases();
  ProbeBands();
  ProbeNonlinearity();
  LayOutResiduals(is_breakpoint);
  SetUpEvaluation();
}

// Evaluation points: the breakpoints and, between neighbours, intermediate_points more
// that carry only the rows of also_between constraints (no cost: weight 0).
std::vector<bool> NtgEvaluator::LayOutPoints() {
  const int n_bp = problem_.num_breakpoints;
  const int m = std::max(problem_.intermediate_points, 0);
  std::vector<bool> is_breakpoint;
  for (int b = 0; b < n_bp; ++b) {
    s_.push_back(static_cast<double>(b) / (n_bp - 1));
    quad_w_.push_back((b == 0 || b == n_bp - 1 ? 0.5 : 1.0) / (n_bp - 1));  // trapezoid on [0,1]
    is_breakpoint.push_back(true);
    for (int q = 1; b + 1 < n_bp && q <= m; ++q) {
      s_.push_back((b + static_cast<double>(q) / (m + 1)) / (n_bp - 1));
      quad_w_.push_back(0.0);
      is_breakpoint.push_back(false);
    }
  }
  return is_breakpoint;
}

// Output j: its flat entries, coefficients, the ones its boundary values fix (and the
// inverses that fix them), its free ones from variable *var on, and its time-shift refit.
void NtgEvaluator::LayOutOutput(int j, int* var) {
  const OutputSpec& out = problem_.outputs[j];
  flat_offset_.push_back(problem_.FlatOffset(j));
  max_der_.push_back(out.max_derivative);
  flat_output_.insert(flat_output_.end(), out.max_derivative + 1, j);
  num_coef_.push_back(out.spline.NumCoefficients());
  knots_.push_back(model::MakeClampedKnots(out.spline));
  const int p = num_coef_.back();
  const int r0 = j < static_cast<int>(problem_.initial_values.size())
                     ? static_cast<int>(problem_.initial_values[j].size()) : 0;
  const int r1 = j < static_cast<int>(problem_.final_values.size())
                     ? static_cast<int>(problem_.final_values[j].size()) : 0;
  r0_.push_back(r0);
  r1_.push_back(r1);
  init_values_.push_back(r0 ? Eigen::Map<const Eigen::VectorXd>(problem_.initial_values[j].data(), r0)
                            : Eigen::VectorXd());
  final_values_.push_back(r1 ? Eigen::Map<const Eigen::VectorXd>(problem_.final_values[j].data(), r1)
                             : Eigen::VectorXd());
  const int k = out.spline.order;
  const Eigen::MatrixXd b0 = model::BasisDerivatives(knots_[j], k, 0.0, std::max(r0 - 1, 0));
  const Eigen::MatrixXd b1 = model::BasisDerivatives(knots_[j], k, 1.0, std::max(r1 - 1, 0));
  l0_inv_.push_back(r0 ? Eigen::MatrixXd(b0.topLeftCorner(r0, r0).inverse()) : Eigen::MatrixXd());
  l1_inv_.push_back(r1 ? Eigen::MatrixXd(b1.topRightCorner(r1, r1).inverse()) : Eigen::MatrixXd());
  std::vector<int> free;
  for (int c = r0; c < p - r1; ++c) free.push_back(c);
  free_index_.push_back(free);
  var_offset_.push_back(*var);
  num_free_.push_back(static_cast<int>(free.size()));
  *var += static_cast<int>(free.size());
  // Time-shift refit on a grid of 3p points.
  const int n_grid = 3 * p;
  Eigen::MatrixXd b(n_grid, p);
  Eigen::VectorXd grid(n_grid);
  for (int g = 0; g < n_grid; ++g) {
    grid(g) = static_cast<double>(g) / (n_grid - 1);
    b.row(g) = model::BasisDerivatives(knots_[j], k, grid(g), 0).row(0);
  }
  shift_grid_.push_back(grid);
  shift_pinv_.push_back((b.transpose() * b).ldlt().solve(b.transpose()));
}

// The basis (with derivatives) of every output at every point, over all its coefficients,
// its free ones, and those its initial values fix; the initial values' columns.
void NtgEvaluator::TabulateBases() {
  const int n_pts = static_cast<int>(s_.size());
  basis_.resize(n_pts);
  basis_free_.resize(n_pts);
  for (int i = 0; i < n_pts; ++i) {
    for (int j = 0; j < num_outputs_; ++j) {
      const Eigen::MatrixXd b =
          model::BasisDerivatives(knots_[j], problem_.outputs[j].spline.order, s_[i], max_der_[j]);
      Eigen::MatrixXd bf(b.rows(), num_free_[j]);
      for (int c = 0; c < num_free_[j]; ++c) bf.col(c) = b.col(free_index_[j][c]);
      basis_[i].push_back(b);
      basis_free_[i].push_back(bf);
    }
  }

  for (int j = 0; j < num_outputs_; ++j) {
    initial_offset_.push_back(num_initial_values_);
    num_initial_values_ += r0_[j];
  }
  basis_initial_.resize(n_pts);
  for (int i = 0; i < n_pts; ++i) {
    for (int j = 0; j < num_outputs_; ++j) {
      basis_initial_[i].push_back(r0_[j] ? Eigen::MatrixXd(basis_[i][j].leftCols(r0_[j]) * l0_inv_[j])
                                         : Eigen::MatrixXd());
    }
  }
}

// Sparsity: the free coefficients of each output with a nonzero basis entry at each point.
void NtgEvaluator::ProbeBands() {
  const int n_pts = static_cast<int>(s_.size());
  band_.resize(n_pts);
  for (int i = 0; i < n_pts; ++i) {
    for (int j = 0; j < num_outputs_; ++j) {
      const Eigen::MatrixXd& bf = basis_free_[i][j];
      int first = bf.cols();
      int last = -1;
      for (int c = 0; c < bf.cols(); ++c) {
        if (bf.col(c).cwiseAbs().maxCoeff() == 0.0) continue;
        first = std::min(first, c);
        last = c;
      }
      band_[i].push_back(last < 0 ? Band{0, 0} : Band{first, last - first + 1});
    }
  }
}

// Structure of every function, learned from the function (FindNonlinearEntries) around
// the problem's initial values; the hint of NonlinearFlatMask() is checked against it.
void NtgEvaluator::ProbeNonlinearity() {
  Eigen::VectorXd center = Eigen::VectorXd::Zero(num_flat_);
  for (int j = 0; j < num_outputs_; ++j) {
    for (int d = 0; d < std::min(r0_[j], max_der_[j] + 1); ++d) {
      center(flat_offset_[j] + d) = init_values_[j](d);
    }
  }
  auto add_structure = [&](const PointFunction* f, std::string name) {
    if (f == nullptr) return;
    FunctionStructure fs;
    fs.function = f;
    fs.name = std::move(name);
    fs.probed = FindNonlinearEntries(*f, problem_.horizon_s, center, &fs.nonlinear);
    const uint64_t hint = f->NonlinearFlatMask();
    for (int k = 0; k < num_flat_ && hint_error_.empty(); ++k) {
      const bool declared = k < 64 ? ((hint >> k) & 1u) != 0 : hint != 0;
      if (fs.probed && fs.nonlinear[k] && !declared) {
        hint_error_ = fs.name + ": NonlinearFlatMask() declares flat entry " + std::to_string(k) +
                      " affine, but the function's Jacobian moves with it";
      }
    }
    structure_.push_back(std::move(fs));
  };
  add_structure(problem_.initial_cost.get(), "initial_cost");
  add_structure(problem_.integrated_cost.get(), "integrated_cost");
  add_structure(problem_.final_cost.get(), "final_cost");
  for (size_t c = 0; c < problem_.initial_constraints.size(); ++c) {
    add_structure(problem_.initial_constraints[c].function.get(), "initial_constraints[" + std::to_string(c) + "]");
  }
  for (size_t c = 0; c < problem_.trajectory_constraints.size(); ++c) {
    add_structure(problem_.trajectory_constraints[c].function.get(),
                  "trajectory_constraints[" + std::to_string(c) + "]");
  }
  for (size_t c = 0; c < problem_.final_constraints.size(); ++c) {
    add_structure(problem_.final_constraints[c].function.get(), "final_constraints[" + std::to_string(c) + "]");
  }
}

// Residual layout: costs first, then constraint rows; each term with its function's
// structure.
void NtgEvaluator::LayOutResiduals(const std::vector<bool>& is_breakpoint) {
  auto nonlinear_of = [this](const PointFunction* f) -> const std::vector<char>* {
    for (const FunctionStructure& fs : structure_) {
      if (fs.function == f) return &fs.nonlinear;
    }
    return nullptr;
  };
  const int n_pts = static_cast<int>(s_.size());
  terms_.resize(n_pts);
  int res = 0;
  auto add_cost = [&](const PointFunction* f, int point, Kind kind) {
    if (f == nullptr) return;
    terms_[point].push_back({f, kind, res, -1, nullptr, nullptr, nonlinear_of(f)});
    res += f->NumValues();
  };
  add_cost(problem_.initial_cost.get(), 0, Kind::kCost);
  for (int i = 0; i < n_pts; ++i) {
    if (is_breakpoint[i]) add_cost(problem_.integrated_cost.get(), i, Kind::kQuadratureCost);
  }
  add_cost(problem_.final_cost.get(), n_pts - 1, Kind::kCost);
  int rows = 0;
  auto add_constraint = [&](const PointConstraint& c, int point) {
    terms_[point].push_back(
        {c.function.get(), Kind::kConstraint, res, rows, &c.lower, &c.upper, nonlinear_of(c.function.get())});
    res += c.function->NumValues();
    rows += c.function->NumValues();
  };
  for (const auto& c : problem_.initial_constraints) add_constraint(c, 0);
  for (int i = 0; i < n_pts; ++i) {
    for (const auto& c : problem_.trajectory_constraints) {
      if (is_breakpoint[i] || c.also_between) add_constraint(c, i);
    }
  }
  for (const auto& c : problem_.final_constraints) add_constraint(c, n_pts - 1);
  num_constraint_rows_ = rows;
  num_residuals_ = res;
}

void NtgEvaluator::SetUpEvaluation() {
  c_.resize(num_outputs_);
  dc_.resize(num_outputs_);
  for (int j = 0; j < num_outputs_; ++j) {
    c_[j] = Eigen::VectorXd::Zero(num_coef_[j]);
    dc_[j] = Eigen::VectorXd::Zero(num_coef_[j]);
  }
  z_.resize(num_flat_);
  dz_dlogt_.resize(num_flat_);
  int max_values = 1;
  int max_point_values = 1;
  for (auto& point_terms : terms_) {
    int sum = 0;
    for (Term& term : point_terms) {
      term.point_value_offset = sum;
      term.curved = std::find(term.nonlinear->begin(), term.nonlinear->end(), 1) != term.nonlinear->end();
      max_values = std::max(max_values, term.function->NumValues());
      sum += term.function->NumValues();
    }
    max_point_values = std::max(max_point_values, sum);
  }
  const int max_der = *std::max_element(max_der_.begin(), max_der_.end());
  values_buf_.resize(max_values);
  row_scale_buf_.resize(max_values);
  dval_buf_.resize(max_values);
  jf_buf_.resize(static_cast<size_t>(max_values) * (num_flat_ + 1));
  jz_buf_.resize(static_cast<size_t>(max_values) * (max_der + 1));
  curv_weights_.resize(max_point_values);
  curv_bz_ = Eigen::MatrixXd::Zero(num_flat_, num_variables_);
  curv_hz_.resize(num_flat_, num_flat_);
  curv_zp_.resize(num_flat_);
  curv_differenced_.reserve(num_flat_);
  curv_any_nonlinear_.assign(num_flat_, 0);
  inv_pow_.assign(max_der + 1, 1.0);
}

}  // namespace harrier::ntg
