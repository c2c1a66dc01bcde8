#include "harrier/planner/hover_mpc.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "harrier/fan_problem/fan_problem.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan_flat.hpp"

namespace harrier::planner {
namespace {

using fan_problem::FlatMapMemo;
namespace flat = model::flat;

// x_hat of eq. (21): Z's state part (target-relative positions), theta from hover.
template <typename T>
void HoverStateError(const T* z, T* x_hat) {
  x_hat[0] = z[flat::kX];
  x_hat[1] = z[flat::kZ];
  x_hat[2] = z[flat::kTheta] - model::kPi / 2;
  x_hat[3] = z[flat::kXDot];
  x_hat[4] = z[flat::kZDot];
  x_hat[5] = z[flat::kThetaDot];
}

// Residuals (sqrt(Q) x_hat, sqrt(R) u_hat): 1/2 |r|^2 = q(x, u) of eq. (21).
struct HoverStageCost {
  std::shared_ptr<FlatMapMemo> flat;
  Eigen::Matrix<double, 6, 1> sqrt_q;
  Eigen::Vector2d sqrt_r;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    T x_hat[6], u[2], phi;
    HoverStateError(z, x_hat);
    flat->InputsAndResidual(z, u, &phi);
    for (int i = 0; i < 6; ++i) r[i] = sqrt_q(i) * x_hat[i];
    r[6] = sqrt_r(0) * (u[0] - flat->params().mg_eff_n);
    r[7] = sqrt_r(1) * u[1];
    return true;
  }
};

// Residuals sqrt(2 gamma) L' x_hat(T): 1/2 |r|^2 = V = gamma x_hat'P x_hat.
struct HoverTerminalCost {
  model::StateMatrix m;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* r) const {
    Eigen::Matrix<T, 6, 1> x_hat;
    HoverStateError(z, x_hat.data());
    Eigen::Map<Eigen::Matrix<T, 6, 1>> out(r);
    out = m.cast<T>() * x_hat;
    return true;
  }
};

// Environment rows (HoverMpcConfig): positions are Z's (target-relative) plus the target.
struct AltitudeRow {
  std::shared_ptr<const HoverTarget> target;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    g[0] = z[flat::kZ] + target->z_m;
    return true;
  }
};

struct CircleRow {
  std::shared_ptr<const HoverTarget> target;
  model::KeepOutCircle circle;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    const T dx = z[flat::kX] + (target->x_m - circle.x_m);
    const T dz = z[flat::kZ] + (target->z_m - circle.z_m);
    g[0] = (dx * dx + dz * dz) / (circle.radius_m * circle.radius_m);
    return true;
  }
};

struct BoxRow {
  std::shared_ptr<const HoverTarget> target;
  model::KeepOutBox box;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    const double a = 0.5 * (box.x_max_m - box.x_min_m);
    const double b = 0.5 * (box.z_max_m - box.z_min_m);
    const T dx = (z[flat::kX] + (target->x_m - 0.5 * (box.x_min_m + box.x_max_m))) / a;
    const T dz = (z[flat::kZ] + (target->z_m - 0.5 * (box.z_min_m + box.z_max_m))) / b;
    const T dx2 = dx * dx;
    const T dz2 = dz * dz;
    g[0] = 0.5 * (dx2 * dx2 + dz2 * dz2);
    return true;
  }
};

constexpr uint64_t kPositionsFlat = flat::Bit(flat::kX) | flat::Bit(flat::kZ);

ntg::PointConstraint AtLeastOne(std::unique_ptr<ntg::PointFunction> f) {
  ntg::PointConstraint c;
  c.function = std::move(f);
  c.lower = Eigen::VectorXd::Constant(1, 1.0);
  c.upper = Eigen::VectorXd::Constant(1, ntg::kInf);
  c.also_between = true;  // a fast plan would jump a small region between breakpoints
  return c;
}

void AddEnvironment(const HoverMpcConfig& cfg, const std::shared_ptr<const HoverTarget>& target,
                    ntg::OcpProblem* p) {
  constexpr int kFlat = model::kDuctedFanFlatDim;
  if (std::isfinite(cfg.z_floor_m) || std::isfinite(cfg.z_ceiling_m)) {
    ntg::PointConstraint c;
    c.function = ntg::MakeAutoDiffPointFunction<1, kFlat>(AltitudeRow{target}, 0);
    c.lower = Eigen::VectorXd::Constant(1, cfg.z_ceiling_m + cfg.region_margin_m);
    c.upper = Eigen::VectorXd::Constant(1, cfg.z_floor_m - cfg.region_margin_m);
    c.also_between = true;
    p->trajectory_constraints.push_back(std::move(c));
  }
  for (model::KeepOutCircle k : cfg.circles) {
    k.radius_m += cfg.region_margin_m;
    p->trajectory_constraints.push_back(
        AtLeastOne(ntg::MakeAutoDiffPointFunction<1, kFlat>(CircleRow{target, k}, kPositionsFlat)));
  }
  for (model::KeepOutBox b : cfg.boxes) {
    b.x_min_m -= cfg.region_margin_m;
    b.x_max_m += cfg.region_margin_m;
    b.z_min_m -= cfg.region_margin_m;
    b.z_max_m += cfg.region_margin_m;
    p->trajectory_constraints.push_back(
        AtLeastOne(ntg::MakeAutoDiffPointFunction<1, kFlat>(BoxRow{target, b}, kPositionsFlat)));
  }
}

}  // namespace

model::Customization EnvironmentOf(const HoverMpcConfig& c) {
  model::Customization env;
  if (std::isfinite(c.z_floor_m)) env.z_floor_m = c.z_floor_m;
  if (std::isfinite(c.z_ceiling_m)) env.z_ceiling_m = c.z_ceiling_m;
  env.circles = c.circles;
  env.boxes = c.boxes;
  return env;
}

HoverMpcConfig Customized(const HoverMpcConfig& base, const model::Customization& c) {
  HoverMpcConfig cfg = base;
  cfg.params = model::Customized(base.params, c);
  if (c.q_diag) cfg.q_diag = *c.q_diag;
  if (c.r_diag) cfg.r_diag = *c.r_diag;
  if (c.clf_gamma) cfg.clf_gamma = *c.clf_gamma;
  if (c.horizon_s) cfg.horizon_s = *c.horizon_s;
  if (c.fxb_bounds) {
    cfg.fxb_min_n = c.fxb_bounds->min_n;
    cfg.fxb_max_n = c.fxb_bounds->max_n;
  }
  if (c.fzb_bounds) {
    cfg.fzb_min_n = c.fzb_bounds->min_n;
    cfg.fzb_max_n = c.fzb_bounds->max_n;
  }
  if (c.z_floor_m) cfg.z_floor_m = *c.z_floor_m;
  if (c.z_ceiling_m) cfg.z_ceiling_m = *c.z_ceiling_m;
  cfg.circles = c.circles;
  cfg.boxes = c.boxes;
  return cfg;
}

std::string PlausibleCustomization(const HoverMpcConfig& base, const model::Customization& c) {
  const auto num = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  // A damaged actuator narrows the bounds; none widens them past the configured ones (the
  // actuator cannot push harder, nor F_Xb pull).
  const auto within = [&](const char* field, const std::optional<model::InputBounds>& b, double lo,
                          double hi) -> std::string {
    if (!b || (b->min_n >= lo && b->max_n <= hi)) return "";
    return std::string(field) + " [" + num(b->min_n) + ", " + num(b->max_n) +
           "] N: outside the configured [" + num(lo) + ", " + num(hi) + "] N (a customization may narrow them only)";
  };
  std::string e = within("fxb_bounds", c.fxb_bounds, base.fxb_min_n, base.fxb_max_n);
  if (e.empty()) e = within("fzb_bounds", c.fzb_bounds, base.fzb_min_n, base.fzb_max_n);
  if (!e.empty()) return e;
  // A payload or a worn part changes the model by tens of percent, a typo by a factor.
  const auto near = [&](const char* field, const std::optional<double>& v, double configured,
                        const char* unit) -> std::string {
    if (!v || (*v >= configured / kMaxModelFactor && *v <= configured * kMaxModelFactor)) return "";
    return std::string(field) + " = " + num(*v) + " " + unit + ": not within a factor " +
           num(kMaxModelFactor) + " of the configured " + num(configured) + " " + unit;
  };
  e = near("mass_kg", c.mass_kg, base.params.mass_kg, "kg");
  if (e.empty()) e = near("inertia_kg_m2", c.inertia_kg_m2, base.params.inertia_kg_m2, "kg m^2");
  if (e.empty()) e = near("mg_eff_n", c.mg_eff_n, base.params.mg_eff_n, "N");
  if (!e.empty()) return e;
  // A mission retunes the cost by a decade or two; 1e6 or 0 is a typo, or removes the term.
  const auto weight = [&](const std::string& field, double v, double configured) -> std::string {
    const double lo = configured / kMaxWeightFactor, hi = configured * kMaxWeightFactor;
    if (configured == 0.0 ? v <= kMaxWeightFactor : (v >= lo && v <= hi)) return "";
    return field + " = " + num(v) + ": not within a factor " + num(kMaxWeightFactor) +
           " of the configured " + num(configured);
  };
  for (int i = 0; i < 6 && c.q_diag && e.empty(); ++i) {
    e = weight("q_diag[" + std::to_string(i) + "]", (*c.q_diag)(i), base.q_diag(i));
  }
  for (int i = 0; i < 2 && c.r_diag && e.empty(); ++i) {
    e = weight("r_diag[" + std::to_string(i) + "]", (*c.r_diag)(i), base.r_diag(i));
  }
  if (e.empty() && c.clf_gamma) e = weight("clf_gamma", *c.clf_gamma, base.clf_gamma);
  if (e.empty() && c.horizon_s &&
      !(*c.horizon_s >= base.horizon_s / kMaxHorizonFactor && *c.horizon_s <= base.horizon_s * kMaxHorizonFactor)) {
    e = "horizon_s = " + num(*c.horizon_s) + " s: not within a factor " + num(kMaxHorizonFactor) +
        " of the configured " + num(base.horizon_s) + " s";
  }
  return e;
}

std::string ValidateCustomization(const HoverMpcConfig& base, const model::Customization& c,
                                  double x_m, double z_m) {
  std::string e = model::Validate(c, x_m, z_m);
  if (!e.empty()) return e;
  e = PlausibleCustomization(base, c);
  if (!e.empty()) return e;
  e = Customized(base, c).Validate();
  return e.empty() ? e : "planner config." + e;
}

std::string HoverMpcConfig::Validate() const {
  auto bad = [](const char* f, double v, const char* rule) {
    return std::string(f) + " = " + std::to_string(v) + ": " + rule;
  };
  std::string e = params.Validate();
  if (!e.empty()) return "params." + e;
  e = spline.Validate();
  if (!e.empty()) return "spline." + e;
  if (spline.order < 3) return bad("spline.order", spline.order, "must be >= 3 (second derivatives)");
  const int fixed = tie_initial_input ? 3 : 2;
  if (spline.NumCoefficients() <= fixed) {
    return bad("spline coefficients", spline.NumCoefficients(), "must exceed the eliminated initial values");
  }
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) return bad("horizon_s", horizon_s, "must be finite and > 0");
  if (num_breakpoints < 2) return bad("num_breakpoints", num_breakpoints, "must be >= 2");
  if (intermediate_points < 0 || intermediate_points > 100) {
    return bad("intermediate_points", intermediate_points, "must be in [0, 100]");
  }
  if ((q_diag.array() < 0).any()) return "q_diag: entries must be >= 0";
  if ((r_diag.array() <= 0).any()) return "r_diag: entries must be > 0";
  if (!(clf_gamma >= 0.0)) return bad("clf_gamma", clf_gamma, "must be >= 0");
  if (!(fxb_min_n < fxb_max_n)) return bad("fxb_min_n", fxb_min_n, "must be < fxb_max_n");
  if (!(max_z_excursion_m > 0.0)) {
    return bad("max_z_excursion_m", max_z_excursion_m, "must be > 0 (kInf: none)");
  }
  if (!(fzb_min_n < fzb_max_n)) return bad("fzb_min_n", fzb_min_n, "must be < fzb_max_n");
  if (!(cold_check_ratio == 0.0 || cold_check_ratio >= 1.0) || !std::isfinite(cold_check_ratio)) {
    return bad("cold_check_ratio", cold_check_ratio, "must be 0 (off) or finite and >= 1");
  }
  if (!(rti_max_violation > 0.0) || !std::isfinite(rti_max_violation)) {
    return bad("rti_max_violation", rti_max_violation, "must be finite and > 0");
  }
  if (!(cold_check_floor >= 0.0) || !std::isfinite(cold_check_floor)) {
    return bad("cold_check_floor", cold_check_floor, "must be finite and >= 0");
  }
  if (!(params.mg_eff_n > fxb_min_n && params.mg_eff_n < fxb_max_n)) {
    return bad("fxb_max_n", fxb_max_n, "hover thrust m g_eff must lie strictly inside the F_Xb bounds");
  }
  if (!(region_margin_m >= 0.0) || !std::isfinite(region_margin_m)) {
    return bad("region_margin_m", region_margin_m, "must be finite and >= 0");
  }
  if (!(z_ceiling_m + 2.0 * region_margin_m < z_floor_m) || std::isnan(z_floor_m) ||
      std::isnan(z_ceiling_m)) {
    return bad("z_ceiling_m", z_ceiling_m, "must be above the floor (smaller z than z_floor_m)");
  }
  e = solver.Validate();
  if (!e.empty()) return "solver." + e;
  return {};
}

ntg::OcpProblem MakeHoverMpcProblem(const HoverMpcConfig& cfg, const HoverClf& clf,
                                    std::shared_ptr<const HoverTarget> target) {
  const std::string err = cfg.Validate();
  if (!err.empty()) throw std::invalid_argument("MakeHoverMpcProblem(): config." + err);
  if (!clf.ok) throw std::invalid_argument("MakeHoverMpcProblem(): " + clf.message);
  if (EnvironmentOf(cfg).has_regions() && !target) {
    throw std::invalid_argument("MakeHoverMpcProblem(): an environment needs the target");
  }
  ntg::OcpProblem p;
  p.outputs = fan_problem::Outputs(cfg.spline);
  p.num_breakpoints = cfg.num_breakpoints;
  p.horizon_s = cfg.horizon_s;
  p.free_final_time = false;
  // Eliminated initial values (set per solve): (x, x' [, x'']), (z, z' [, z'']), (theta, theta').
  const std::vector<double> position(cfg.tie_initial_input ? 3 : 2, 0.0);
  p.initial_values = {position, position, {model::kPi / 2, 0}};
  const auto flat = std::make_shared<FlatMapMemo>(cfg.params);
  p.integrated_cost = ntg::MakeAutoDiffPointFunction<8, model::kDuctedFanFlatDim>(
      HoverStageCost{flat, cfg.q_diag.cwiseSqrt(), cfg.r_diag.cwiseSqrt()},
      model::kDuctedFanNonlinearFlat);
  // Linear in Z: x_hat is Z's state part.
  p.final_cost = ntg::MakeAutoDiffPointFunction<6, model::kDuctedFanFlatDim>(
      HoverTerminalCost{clf.residual_matrix}, 0);
  p.intermediate_points = cfg.intermediate_points;
  p.trajectory_constraints.push_back(fan_problem::DynamicsConstraint(flat));
  p.trajectory_constraints.push_back(fan_problem::InputConstraint(flat, fan_problem::InputBoxOf(cfg), true));
  if (std::isfinite(cfg.max_z_excursion_m)) {
    p.trajectory_constraints.push_back(fan_problem::AltitudeExcursionConstraint(cfg.max_z_excursion_m));
  }
  AddEnvironment(cfg, target, &p);
  return p;
}

HoverMpc::HoverMpc(const HoverMpcConfig& config) : config_(config) {
  const std::string err = config_.Validate();
  if (!err.empty()) throw std::invalid_argument("HoverMpc(): config." + err);
  clf_ = ComputeHoverClf(config_.params, config_.q_diag, config_.r_diag, config_.clf_gamma);
  if (!clf_.ok) throw std::invalid_argument("HoverMpc(): " + clf_.message);
  solver_ = std::make_unique<ntg::NtgSolver>(MakeHoverMpcProblem(config_, clf_, target_),
                                             config_.solver);
}

void HoverMpc::Reset() {
  has_previous_ = false;
  solver_->ResetMultipliers();
}

namespace {
// How far an estimate may come from the time a real-time iteration was prepared for [s].
constexpr double kRealTimeWindowS = 0.05;
}  // namespace

void HoverMpc::ColdGuess(const model::StateVector& x0_rel) {
  const int n = config_.spline.NumCoefficients();
  // Positions ramp from x0 to the target over the horizon; theta at hover.
  const Eigen::VectorXd ramp = Eigen::VectorXd::LinSpaced(n, 1.0, 0.0);
  solver_->SetGuess({x0_rel(model::kX) * ramp, x0_rel(model::kZ) * ramp,
                     Eigen::VectorXd::Constant(n, model::kPi / 2)});
}

void CopyResult(const ntg::NtgResult& r, PlannerSolution* out) {
  out->status = r.status;
  out->message = r.message;
  out->cost = r.cost;
  out->max_violation = r.max_violation;
  out->iterations = r.inner_iterations;
  out->outer_iterations = r.outer_iterations;
  out->solve_time_s = r.solve_time_s;
  out->trajectory = r.trajectory;
}

PlannerSolution HoverMpc::Solve(double t_s, const model::StateVector& x0,
                                              const model::InputVector& u_prev_at_t0,
                                              const HoverTarget& target) {
  PlannerSolution out;
  out.t0_s = t_s;
  if (!std::isfinite(t_s) || !x0.allFinite() || !std::isfinite(target.x_m) ||
      !std::isfinite(target.z_m) || (config_.tie_initial_input && !u_prev_at_t0.allFinite())) {
    out.status = ntg::NtgStatus::kInvalidInput;
    out.message = "Solve(): non-finite time, state, input or target";
    return out;
  }
  *target_ = target;  // before any evaluation of the environment rows
  model::StateVector x_rel = x0;
  x_rel(model::kX) -= target.x_m;
  x_rel(model::kZ) -= target.z_m;
  const std::vector<std::vector<double>> initial = InitialValues(x_rel, u_prev_at_t0);
  if (!solver_->SetInitialValues(flat::kOutputX, initial[flat::kOutputX]) ||
      !solver_->SetInitialValues(flat::kOutputZ, initial[flat::kOutputZ]) ||
      !solver_->SetInitialValues(flat::kOutputTheta, initial[flat::kOutputTheta])) {
    out.status = ntg::NtgStatus::kInvalidInput;
    out.message = "Solve(): initial values rejected";
    return out;
  }
  // dt < 0 only after PrepareRealTime() shifted the plan to an estimate that came early:
  // the plan is then a few ms ahead, close enough to warm-start from unshifted.
  const double dt = t_s - t_prev_s_;
  const bool warm = has_previous_ && dt > -kRealTimeWindowS && dt < config_.horizon_s;
  if (warm) {
    if (dt >= 0.0) solver_->ShiftGuess(dt);
    // Re-express the previous (relative) guess relative to the new target.
    model::SplineTrajectory g = solver_->CurrentTrajectory();
    std::vector<Eigen::VectorXd> c;
    for (const auto& o : g.outputs) c.push_back(o.coefficients);
    c[flat::kOutputX].array() += target_prev_.x_m - target.x_m;
    c[flat::kOutputZ].array() += target_prev_.z_m - target.z_m;
    solver_->SetGuess(c);
  }
  const double check_above = config_.cold_check_ratio > 0.0
                                 ? config_.cold_check_ratio * reference_cost_ + config_.cold_check_floor
                                 : ntg::kInf;  // Lyapunov check (HoverMpcConfig::cold_check_ratio)
  fan_problem::WarmSolveReport report;
  ntg::NtgResult r = fan_problem::WarmStartedSolve(
      solver_.get(), warm,
      [&] {
        solver_->ResetMultipliers();
        ColdGuess(x_rel);
      },
      config_.solver.max_solve_time_s, check_above, &report);
  out.warm_started = report.warm_started;
  out.cold_checked = report.cold_checked;
  out.cold_kept = report.cold_kept;
  if (report.cold_checked) reference_cost_ = r.cost;
  if (r.ok()) reference_cost_ = has_previous_ ? std::min(reference_cost_, r.cost) : r.cost;
  Publish(r, t_s, target, &out);
  return out;
}

std::vector<std::vector<double>> HoverMpc::InitialValues(const model::StateVector& x_rel,
                                                         const model::InputVector& u_prev) const {
  const fan_problem::InputBox box = fan_problem::InputBoxOf(config_);
  return fan_problem::InitialValues(config_.params, x_rel, u_prev,
                                    config_.tie_initial_input ? &box : nullptr);
}

void HoverMpc::Publish(const ntg::NtgResult& r, double t_s, const HoverTarget& target, PlannerSolution* out) {
  CopyResult(r, out);
  out->trajectory.outputs[flat::kOutputX].coefficients.array() += target.x_m;
  out->trajectory.outputs[flat::kOutputZ].coefficients.array() += target.z_m;
  has_previous_ = r.ok();
  t_prev_s_ = t_s;
  target_prev_ = target;
  rti_prepared_ = false;
  if (!r.ok()) solver_->ResetMultipliers();
}

PlannerSolution HoverMpc::SolveRealTime(double t_s, const model::StateVector& x0,
                                        const model::InputVector& u_prev_at_t0, const HoverTarget& target) {
  const bool usable = rti_prepared_ && std::isfinite(t_s) && std::abs(t_s - rti_t_s_) <= kRealTimeWindowS &&
                      target.x_m == target_prev_.x_m && target.z_m == target_prev_.z_m && x0.allFinite() &&
                      (!config_.tie_initial_input || u_prev_at_t0.allFinite());
  if (!usable) return Solve(t_s, x0, u_prev_at_t0, target);
  PlannerSolution out;
  out.t0_s = t_s;
  out.warm_started = true;
  out.real_time = true;
  model::StateVector x_rel = x0;
  x_rel(model::kX) -= target.x_m;
  x_rel(model::kZ) -= target.z_m;
  const ntg::NtgResult r = solver_->FeedbackRealTimeIteration(InitialValues(x_rel, u_prev_at_t0));
  if (!r.ok()) {
    // The QP failed (its variables are unchanged): a full solve from the same plan.
    PlannerSolution full = Solve(t_s, x0, u_prev_at_t0, target);
    full.solve_time_s += r.solve_time_s;
    return full;
  }
  Publish(r, t_s, target, &out);
  return out;
}

ntg::NtgSolver::RealTimePreparation HoverMpc::PrepareRealTime(double t_next_s) {
  rti_prepared_ = false;
  ntg::NtgSolver::RealTimePreparation prep;
  const double dt = t_next_s - t_prev_s_;
  if (!has_previous_ || !(dt >= 0.0 && dt < config_.horizon_s)) {
    prep.message = "PrepareRealTime(): no plan to prepare from at this time";
    return prep;
  }
  // The published plan's own cost and violation: the iterations' progress (the shift below
  // adds the refit's error, which the next iteration removes).
  double plan_cost = 0.0;
  double plan_violation = 0.0;
  if (!solver_->Measure(&plan_cost, &plan_violation)) plan_violation = ntg::kInf;
  // The plan's own state and input at t_next_s: the prediction of the next estimate.
  const model::DesiredPoint p =
      model::EvaluateDuctedFanTrajectory(config_.params, solver_->CurrentTrajectory(), dt);
  solver_->ShiftGuess(dt);
  t_prev_s_ = t_next_s;  // the solver's plan now starts there (a fallback Solve() shifts from it)
  const std::vector<std::vector<double>> initial = InitialValues(p.state, p.input);
  for (int j = 0; j < 3; ++j) solver_->SetInitialValues(j, initial[j]);
  rti_t_s_ = t_next_s;
  const bool far = plan_violation > config_.rti_max_violation ||
                   (config_.cold_check_ratio > 0.0 &&
                    plan_cost > config_.cold_check_ratio * reference_cost_ + config_.cold_check_floor);
  if (far) {  // the next estimate gets a full solve, from this shifted plan
    prep.status = ntg::NtgStatus::kMaxIterations;
    prep.message = "PrepareRealTime(): the last plan is too far from a solution (max violation " +
                   std::to_string(plan_violation) + ", cost " + std::to_string(plan_cost) + ")";
  } else {
    prep = solver_->PrepareRealTimeIteration();
    rti_prepared_ = prep.status == ntg::NtgStatus::kConverged;
    if (rti_prepared_) reference_cost_ = std::min(reference_cost_, plan_cost);
  }
  prep.cost = plan_cost;
  prep.max_violation = plan_violation;
  return prep;
}

}  // namespace harrier::planner
