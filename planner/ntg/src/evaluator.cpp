#include "evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace harrier::ntg {
namespace {

// AL residual of one constraint row (see solver.hpp): returns r, writes dr/dg and the
// multiplier estimate.
double AlResidual(double g, double lb, double ub, double lambda, double mu, double* dr_dg,
                  double* lambda_new) {
  const double sqrt_mu = std::sqrt(mu);
  if (lb == ub) {
    const double t = lambda + mu * (g - lb);
    *dr_dg = sqrt_mu;
    *lambda_new = t;
    return t / sqrt_mu;
  }
  const double vu = std::isfinite(ub) ? std::max(0.0, std::max(lambda, 0.0) + mu * (g - ub)) : 0.0;
  const double vl = std::isfinite(lb) ? std::min(0.0, std::min(lambda, 0.0) + mu * (g - lb)) : 0.0;
  *dr_dg = sqrt_mu * ((vu > 0.0 ? 1.0 : 0.0) + (vl < 0.0 ? 1.0 : 0.0));
  *lambda_new = vu + vl;
  return (vu + vl) / sqrt_mu;
}

}  // namespace

double NtgEvaluator::Horizon(const double* v) const {
  return problem_.free_final_time ? std::exp(v[num_variables_ - 1]) : fixed_horizon_s_;
}

void NtgEvaluator::FillFixedCoefficients(double horizon_s, std::vector<Eigen::VectorXd>* c,
                                         std::vector<Eigen::VectorXd>* dc) const {
  for (int j = 0; j < num_outputs_; ++j) {
    if (dc) (*dc)[j].setZero();
    // s-derivatives a_d = T^d z^(d) (physical -> normalised time).
    Eigen::VectorXd& a = fill_a_;
    Eigen::VectorXd& da = fill_da_;
    if (r0_[j] > 0) {
      a.resize(r0_[j]);
      da.resize(r0_[j]);
      double t_pow = 1.0;
      for (int d = 0; d < r0_[j]; ++d, t_pow *= horizon_s) {
        a(d) = t_pow * init_values_[j](d);
        da(d) = d * a(d);  // d a_d / d log T
      }
      (*c)[j].head(r0_[j]).noalias() = l0_inv_[j] * a;
      if (dc) (*dc)[j].head(r0_[j]).noalias() = l0_inv_[j] * da;
    }
    if (r1_[j] > 0) {
      a.resize(r1_[j]);
      da.resize(r1_[j]);
      double t_pow = 1.0;
      for (int d = 0; d < r1_[j]; ++d, t_pow *= horizon_s) {
        a(d) = t_pow * final_values_[j](d);
        da(d) = d * a(d);
      }
      (*c)[j].tail(r1_[j]).noalias() = l1_inv_[j] * a;
      if (dc) (*dc)[j].tail(r1_[j]).noalias() = l1_inv_[j] * da;
    }
  }
}

std::vector<Eigen::VectorXd> NtgEvaluator::FullCoefficients(const double* v) const {
  std::vector<Eigen::VectorXd> c(num_outputs_);
  for (int j = 0; j < num_outputs_; ++j) {
    c[j] = Eigen::VectorXd::Zero(num_coef_[j]);
    for (int f = 0; f < num_free_[j]; ++f) c[j](free_index_[j][f]) = v[var_offset_[j] + f];
  }
  FillFixedCoefficients(Horizon(v), &c, nullptr);
  return c;
}

void NtgEvaluator::SetVariablesFromCoefficients(const std::vector<Eigen::VectorXd>& c,
                                                double horizon_s, double* v) const {
  for (int j = 0; j < num_outputs_; ++j) {
    for (int f = 0; f < num_free_[j]; ++f) v[var_offset_[j] + f] = c[j](free_index_[j][f]);
  }
  if (problem_.free_final_time) v[num_variables_ - 1] = std::log(horizon_s);
}

model::SplineTrajectory NtgEvaluator::Trajectory(const double* v) const {
  model::SplineTrajectory traj;
  traj.horizon_s = Horizon(v);
  const std::vector<Eigen::VectorXd> c = FullCoefficients(v);
  for (int j = 0; j < num_outputs_; ++j) {
    model::SplineOutput out;
    out.order = problem_.outputs[j].spline.order;
    out.knots_s = knots_[j];
    for (double& k : out.knots_s) k *= traj.horizon_s;
    out.coefficients = c[j];
    traj.outputs.push_back(std::move(out));
  }
  return traj;
}

bool NtgEvaluator::SetInitialValues(int output, const std::vector<double>& values) {
  if (output < 0 || output >= num_outputs_ || static_cast<int>(values.size()) != r0_[output]) {
    return false;
  }
  for (double x : values) {
    if (!std::isfinite(x)) return false;
  }
  for (int d = 0; d < r0_[output]; ++d) init_values_[output](d) = values[d];
  return true;
}

bool NtgEvaluator::SetFinalValues(int output, const std::vector<double>& values) {
  if (output < 0 || output >= num_outputs_ || static_cast<int>(values.size()) != r1_[output]) {
    return false;
  }
  for (double x : values) {
    if (!std::isfinite(x)) return false;
  }
  for (int d = 0; d < r1_[output]; ++d) final_values_[output](d) = values[d];
  return true;
}

Eigen::VectorXd NtgEvaluator::RefitShifted(int output, const model::SplineTrajectory& old, double dt_s,
                                           double new_horizon_s) const {
  const Eigen::VectorXd& grid = shift_grid_[output];
  Eigen::VectorXd samples(grid.size());
  for (int g = 0; g < grid.size(); ++g) {
    samples(g) = old.EvaluateOutput(output, dt_s + grid(g) * new_horizon_s, 0)(0);
  }
  return shift_pinv_[output] * samples;
}

Eigen::VectorXd NtgEvaluator::InitialValues() const {
  Eigen::VectorXd out(num_initial_values_);
  for (int j = 0; j < num_outputs_; ++j) out.segment(initial_offset_[j], r0_[j]) = init_values_[j];
  return out;
}

bool NtgEvaluator::EvaluateRows(const double* v, const AlMultipliers* al, double* residuals,
                                double* jacobian, double* initial_jacobian) const {
  if (jacobian == nullptr) initial_jacobian = nullptr;
  const bool free_t = problem_.free_final_time;
  const double horizon = Horizon(v);
  const int t_col = num_variables_ - 1;
  for (int j = 0; j < num_outputs_; ++j) {
    for (int f = 0; f < num_free_[j]; ++f) c_[j](free_index_[j][f]) = v[var_offset_[j] + f];
  }
  FillFixedCoefficients(horizon, &c_, free_t ? &dc_ : nullptr);
  Eigen::Map<Eigen::MatrixXd> jac(jacobian, num_residuals_, num_variables_);
  if (jacobian != nullptr) jac.setZero();
  if (initial_jacobian != nullptr) {
    Eigen::Map<Eigen::MatrixXd>(initial_jacobian, num_residuals_, num_initial_values_).setZero();
  }

  const int n_pts = static_cast<int>(s_.size());
  std::vector<double>& inv_pow = inv_pow_;  // T^-d
  inv_pow[0] = 1.0;
  for (size_t d = 1; d < inv_pow.size(); ++d) inv_pow[d] = inv_pow[d - 1] / horizon;
  for (int i = 0; i < n_pts; ++i) {
    // Flat vector Z(t_i) in physical time and its dependence on log T.
    for (int j = 0; j < num_outputs_; ++j) {
      const auto& b = basis_[i][j];
      for (int d = 0; d <= max_der_[j]; ++d) {
        const double scale = inv_pow[d];
        const double zs = b.row(d).dot(c_[j]);
        z_(flat_offset_[j] + d) = scale * zs;
        if (free_t) dz_dlogt_(flat_offset_[j] + d) = scale * (b.row(d).dot(dc_[j]) - d * zs);
      }
    }
    for (const Term& term : terms_[i]) {
      const PointFunction& f = *term.function;
      const int nv = f.NumValues();
      // Views of fixed buffers (terms differ in size: resizing would allocate per term).
      Eigen::Map<Eigen::VectorXd> values(values_buf_.data(), nv);
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jf(
          jf_buf_.data(), nv, num_flat_ + 1);
      if (!f.Evaluate(z_.data(), horizon, values.data(), jacobian ? jf.data() : nullptr)) {
        return false;
      }
      // Row weights: residual = w * values (costs) or the AL residual (constraints).
      Eigen::Map<Eigen::VectorXd> row_scale(row_scale_buf_.data(), nv);
      double dlogw = 0.0;  // d log(w) / d log T
      if (term.kind == Kind::kConstraint) {
        for (int r = 0; r < nv; ++r) {
          if (al == nullptr) {  // SQP: g itself
            residuals[term.residual_offset + r] = values(r);
            row_scale(r) = 1.0;
            continue;
          }
          double dr_dg = 0.0;
          double lambda_new = 0.0;
          residuals[term.residual_offset + r] =
              AlResidual(values(r), (*term.lower)(r), (*term.upper)(r),
                         al->lambda(term.row_offset + r), al->mu, &dr_dg, &lambda_new);
          row_scale(r) = dr_dg;
        }
      } else {
        double w = 1.0;
        if (term.kind == Kind::kQuadratureCost) {
          w = std::sqrt(quad_w_[i] * horizon);
          dlogw = 0.5;
        }
        row_scale.setConstant(w);
        for (int r = 0; r < nv; ++r) residuals[term.residual_offset + r] = w * values(r);
      }
      if (jacobian == nullptr) continue;
      auto rows = jac.middleRows(term.residual_offset, nv);
      for (int j = 0; j < num_outputs_; ++j) {
        if (num_free_[j] == 0 && (initial_jacobian == nullptr || r0_[j] == 0)) continue;
        // d Z_j / d v_j = diag(T^-d) * basis_free: scale the (few) columns of jf instead.
        Eigen::Map<Eigen::MatrixXd> jz(jz_buf_.data(), nv, max_der_[j] + 1);
        for (int d = 0; d <= max_der_[j]; ++d) {
          jz.col(d) = row_scale.cwiseProduct(jf.col(flat_offset_[j] + d)) * inv_pow[d];
        }
        if (initial_jacobian != nullptr && r0_[j] > 0) {
          // d r / d z_j^(q)(0) = jz basis_initial T^q (a_q = T^q z^(q)(0)).
          const Eigen::MatrixXd& bi = basis_initial_[i][j];
          double t_pow = 1.0;
          for (int q = 0; q < r0_[j]; ++q, t_pow *= horizon) {
            double* out = initial_jacobian +
                          static_cast<Eigen::Index>(initial_offset_[j] + q) * num_residuals_ + term.residual_offset;
            for (int r = 0; r < nv; ++r) {
              double sum = 0.0;
              for (int d = 0; d <= max_der_[j]; ++d) sum += jz(r, d) * bi(d, q);
              out[r] = t_pow * sum;
            }
          }
        }
        // Tiny operands (nv x (d+1) times (d+1) x p): a plain loop (the general product
        // packs its operands for blocked kernels, half the evaluation's time; the lazy one
        // pays Eigen's dynamic-size overhead per coefficient).
        const Eigen::MatrixXd& basis = basis_free_[i][j];
        const int nd = max_der_[j] + 1;
        const Band band = band_[i][j];  // the other columns stay zero
        for (int c = band.first; c < band.first + band.count; ++c) {
          double* out = jacobian + static_cast<Eigen::Index>(var_offset_[j] + c) * num_residuals_ +
                        term.residual_offset;
          for (int r = 0; r < nv; ++r) {
            double sum = jz(r, 0) * basis(0, c);
            for (int d = 1; d < nd; ++d) sum += jz(r, d) * basis(d, c);
            out[r] = sum;
          }
        }
      }
      if (free_t) {
        Eigen::Map<Eigen::VectorXd> dval(dval_buf_.data(), nv);
        dval.noalias() = jf.leftCols(num_flat_).lazyProduct(dz_dlogt_);
        dval += jf.col(num_flat_) * horizon;
        rows.col(t_col) = row_scale.cwiseProduct(dval);
        if (dlogw != 0.0) rows.col(t_col) += dlogw * row_scale.cwiseProduct(values);
      }
    }
  }
  return true;
}

bool NtgEvaluator::LagrangianCurvature(const double* v, const Eigen::VectorXd& multipliers,
                                       Eigen::MatrixXd* s) const {
  const double horizon = Horizon(v);
  for (int j = 0; j < num_outputs_; ++j) {
    for (int f = 0; f < num_free_[j]; ++f) c_[j](free_index_[j][f]) = v[var_offset_[j] + f];
  }
  FillFixedCoefficients(horizon, &c_, nullptr);
  s->setZero(num_variables_, num_variables_);
  const int nf = num_flat_;
  Eigen::MatrixXd& bz = curv_bz_;
  Eigen::MatrixXd& hz = curv_hz_;
  Eigen::VectorXd& zp = curv_zp_;
  std::vector<int>& differenced = curv_differenced_;  // the flat entries differenced at a breakpoint
  std::vector<size_t>& curved = curv_curved_;        // the terms with curvature there
  std::vector<char>& any_nonlinear = curv_any_nonlinear_;
  for (int i = 0; i < static_cast<int>(s_.size()); ++i) {
    bz.setZero();
    for (int j = 0; j < num_outputs_; ++j) {
      for (int d = 0; d <= max_der_[j]; ++d) {
        const double scale = d == 0 ? 1.0 : (d == 1 ? 1.0 / horizon : std::pow(horizon, -d));
        z_(flat_offset_[j] + d) = scale * basis_[i][j].row(d).dot(c_[j]);
        if (num_free_[j] > 0) {
          bz.block(flat_offset_[j] + d, var_offset_[j], 1, num_free_[j]) =
              scale * basis_free_[i][j].row(d);
        }
      }
    }
    // Fixed weights per term: w^2 r(Z_i) for costs, the multipliers for constraints.
    const auto& point_terms = terms_[i];
    auto weights = [&](size_t t) {
      return Eigen::Map<Eigen::VectorXd>(curv_weights_.data() + point_terms[t].point_value_offset,
                                         point_terms[t].function->NumValues());
    };
    bool any = false;
    for (size_t t = 0; t < point_terms.size(); ++t) {
      const Term& term = point_terms[t];
      const int nv = term.function->NumValues();
      auto w = weights(t);
      if (term.kind == Kind::kConstraint) {
        w = multipliers.segment(term.row_offset, nv);
      } else {
        if (!term.function->Evaluate(z_.data(), horizon, w.data(), nullptr)) return false;
        w *= term.kind == Kind::kQuadratureCost ? quad_w_[i] * horizon : 1.0;
      }
      any = any || w.squaredNorm() > 0.0;
    }
    if (!any) continue;
    // gamma_t(Z) = dF_t/dZ(Z)' weights_t per term; hz = d(sum_t gamma_t)/dZ by forward
    // differences, over the entries some term is nonlinear in (the structure found at
    // construction): column k sums the differences of the terms nonlinear in entry k (the
    // others' gamma_t stay put).
    auto eval_term = [&](size_t t, const Eigen::VectorXd& z, Eigen::VectorXd* g) {
      const PointFunction& f = *point_terms[t].function;
      const int nv = f.NumValues();
      Eigen::Map<Eigen::VectorXd> vals(values_buf_.data(), nv);
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jf(jf_buf_.data(), nv,
                                                                                          nf + 1);
      if (!f.Evaluate(z.data(), horizon, vals.data(), jf.data())) return false;
      g->noalias() = jf.leftCols(nf).transpose() * weights(t);
      return true;
    };
    if (gamma_terms_.size() < point_terms.size()) gamma_terms_.resize(point_terms.size());
    curved.clear();
    std::fill(any_nonlinear.begin(), any_nonlinear.end(), 0);
    for (size_t t = 0; t < point_terms.size(); ++t) {
      if (!point_terms[t].curved || weights(t).squaredNorm() == 0.0) continue;  // no curvature
      curved.push_back(t);
      const std::vector<char>& nonlinear = *point_terms[t].nonlinear;
      for (int k = 0; k < nf; ++k) any_nonlinear[k] |= nonlinear[k];
      if (!eval_term(t, z_, &gamma_terms_[t])) return false;
    }
    hz.setZero();
    differenced.clear();
    for (int k = 0; k < nf; ++k) {
      if (bz.row(k).squaredNorm() == 0.0) continue;  // fixed at this point
      if (!any_nonlinear[k]) continue;
      differenced.push_back(k);
      const double h = 1e-7 * (1.0 + std::abs(z_(k)));
      zp = z_;
      zp(k) += h;
      for (const size_t t : curved) {
        if (!(*point_terms[t].nonlinear)[k]) continue;
        if (!eval_term(t, zp, &gamma_t_)) return false;
        hz.col(k) += gamma_t_ - gamma_terms_[t];
      }
      hz.col(k) /= h;
    }
    // hz is zero outside the differenced rows and columns (no Jacobian entry depends on an
    // entry whose mask bit is clear), and the row of B for flat entry k of output j is the
    // basis row over j's coefficients only: s += B_K' hs_K B_K block by block, in plain loops
    // (a few rows of at most a dozen columns: a general product's overhead would dominate).
    for (const int ka : differenced) {
      const int ja = flat_output_[ka];
      for (const int kc : differenced) {
        const double w = 0.5 * (hz(ka, kc) + hz(kc, ka));
        if (w == 0.0) continue;
        const int jc = flat_output_[kc];
        const Band bc = band_[i][jc];
        const Band ba = band_[i][ja];
        for (int q = bc.first; q < bc.first + bc.count; ++q) {
          const double wq = w * bz(kc, var_offset_[jc] + q);
          double* col = s->data() + static_cast<Eigen::Index>(var_offset_[jc] + q) * num_variables_ +
                        var_offset_[ja];
          for (int r = ba.first; r < ba.first + ba.count; ++r) col[r] += wq * bz(ka, var_offset_[ja] + r);
        }
      }
    }
  }
  return s->allFinite();
}

void NtgEvaluator::ConstraintBounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const {
  lower->resize(num_constraint_rows_);
  upper->resize(num_constraint_rows_);
  for (const auto& point_terms : terms_) {
    for (const Term& term : point_terms) {
      if (term.kind != Kind::kConstraint) continue;
      const int nv = term.function->NumValues();
      lower->segment(term.row_offset, nv) = *term.lower;
      upper->segment(term.row_offset, nv) = *term.upper;
    }
  }
}

bool NtgEvaluator::Stats(const double* v, const AlMultipliers& al, double* cost,
                         double* max_violation, Eigen::VectorXd* lambda_new) const {
  Eigen::VectorXd r(num_residuals_);
  if (!EvaluateAugmented(v, al, r.data(), nullptr)) return false;
  if (!r.allFinite()) return false;
  // Cost part: every residual before the first constraint row.
  int first_constraint = num_residuals_;
  const double horizon = Horizon(v);
  double viol = 0.0;
  lambda_new->resize(num_constraint_rows_);
  for (int i = 0; i < static_cast<int>(s_.size()); ++i) {
    for (const Term& term : terms_[i]) {
      if (term.kind != Kind::kConstraint) continue;
      first_constraint = std::min(first_constraint, term.residual_offset);
    }
  }
  *cost = 0.5 * r.head(first_constraint).squaredNorm();
  // Constraint values: re-evaluate g at each point (cheap, no Jacobian). EvaluateAugmented()
  // above has left c_ (the full coefficients) and inv_pow_ (T^-d) set for v.
  const std::vector<double>& inv_pow = inv_pow_;
  for (int i = 0; i < static_cast<int>(s_.size()); ++i) {
    for (int j = 0; j < num_outputs_; ++j) {
      for (int d = 0; d <= max_der_[j]; ++d) {
        z_(flat_offset_[j] + d) = inv_pow[d] * basis_[i][j].row(d).dot(c_[j]);
      }
    }
    for (const Term& term : terms_[i]) {
      if (term.kind != Kind::kConstraint) continue;
      const int nv = term.function->NumValues();
      Eigen::Map<Eigen::VectorXd> values(values_buf_.data(), nv);
      if (!term.function->Evaluate(z_.data(), horizon, values.data(), nullptr)) return false;
      for (int k = 0; k < nv; ++k) {
        const double g = values(k);
        const double lb = (*term.lower)(k);
        const double ub = (*term.upper)(k);
        viol = std::max({viol, g - ub, lb - g});
        double dr = 0.0;
        AlResidual(g, lb, ub, al.lambda(term.row_offset + k), al.mu, &dr,
                   &(*lambda_new)(term.row_offset + k));
      }
    }
  }
  *max_violation = viol;
  return std::isfinite(*cost) && std::isfinite(viol);
}

}  // namespace harrier::ntg
