#include "harrier/fan_problem/fan_problem.hpp"

#include <cmath>
#include <utility>

namespace harrier::fan_problem {
namespace {

constexpr int kFlat = model::kDuctedFanFlatDim;

struct DynamicsRow {
  std::shared_ptr<FlatMapMemo> flat;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    T u[2];
    flat->InputsAndResidual(z, u, g);
    g[0] /= flat->params().r_f_m;
    return true;
  }
};

struct InputRows {
  std::shared_ptr<FlatMapMemo> flat;
  template <typename T>
  bool operator()(const T* z, const T& /*horizon*/, T* g) const {
    T phi;
    flat->InputsAndResidual(z, g, &phi);
    return true;
  }
};

struct TimeResidual {
  template <typename T>
  bool operator()(const T* /*z*/, const T& horizon, T* r) const {
    using std::sqrt;
    r[0] = sqrt(2.0 * horizon);
    return true;
  }
};

void AddSolve(const ntg::NtgResult& earlier, ntg::NtgResult* r) {
  r->solve_time_s += earlier.solve_time_s;
  r->inner_iterations += earlier.inner_iterations;
  r->outer_iterations += earlier.outer_iterations;
}

}  // namespace

std::vector<ntg::OutputSpec> Outputs(const model::BSplineSpec& spline) {
  const ntg::OutputSpec out{spline, model::kDuctedFanMaxDerivative};
  return {out, out, out};
}

ntg::PointConstraint DynamicsConstraint(std::shared_ptr<FlatMapMemo> flat) {
  ntg::PointConstraint c;
  c.function = ntg::MakeAutoDiffPointFunction<1, kFlat>(DynamicsRow{std::move(flat)},
                                                        model::kDuctedFanNonlinearFlat);
  c.lower = Eigen::VectorXd::Zero(1);
  c.upper = Eigen::VectorXd::Zero(1);
  return c;
}

ntg::PointConstraint InputConstraint(std::shared_ptr<FlatMapMemo> flat, const InputBox& box,
                                     bool also_between) {
  ntg::PointConstraint c;
  c.function = ntg::MakeAutoDiffPointFunction<2, kFlat>(InputRows{std::move(flat)},
                                                        model::kDuctedFanNonlinearFlat);
  c.lower = Eigen::Vector2d(box.fxb_min_n, box.fzb_min_n);
  c.upper = Eigen::Vector2d(box.fxb_max_n, box.fzb_max_n);
  c.also_between = also_between;
  return c;
}

ntg::PointConstraint AltitudeExcursionConstraint(double max_excursion_m) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(1, kFlat);
  a(0, model::flat::kZ) = 1.0;
  ntg::PointConstraint c;
  c.function = std::make_unique<ntg::LinearPointFunction>(a, Eigen::VectorXd::Zero(1),
                                                          Eigen::VectorXd::Zero(1));
  c.lower = Eigen::VectorXd::Constant(1, -max_excursion_m);
  c.upper = Eigen::VectorXd::Constant(1, max_excursion_m);
  c.also_between = true;
  return c;
}

std::unique_ptr<ntg::PointFunction> TimeCost() {
  return ntg::MakeAutoDiffPointFunction<1, kFlat>(TimeResidual{}, 0);  // no Z at all
}

Eigen::Vector3d TiedAccelerations(const model::DuctedFanParams& params, const model::StateVector& x0,
                                  const model::InputVector& u_prev, const InputBox& box) {
  const model::InputVector u(std::clamp(u_prev(0), box.fxb_min_n, box.fxb_max_n),
                             std::clamp(u_prev(1), box.fzb_min_n, box.fzb_max_n));
  return model::DuctedFanAccelerations<double>(params, x0, u);
}

std::vector<std::vector<double>> InitialValues(const model::DuctedFanParams& params,
                                               const model::StateVector& x0,
                                               const model::InputVector& u_prev, const InputBox* tie) {
  std::vector<double> vx{x0(model::kX), x0(model::kXDot)};
  std::vector<double> vz{x0(model::kZ), x0(model::kZDot)};
  if (tie != nullptr) {
    // The accelerations do not depend on the position: relative coordinates serve.
    const Eigen::Vector3d acc = TiedAccelerations(params, x0, u_prev, *tie);
    vx.push_back(acc(0));
    vz.push_back(acc(1));
  }
  return {vx, vz, {x0(model::kTheta), x0(model::kThetaDot)}};
}

ntg::NtgResult WarmStartedSolve(ntg::NtgSolver* solver, bool warm,
                                const std::function<void()>& cold_guess, double budget_s,
                                double cold_check_above, WarmSolveReport* report) {
  *report = WarmSolveReport{};
  report->warm_started = warm;
  if (!warm) cold_guess();
  ntg::NtgResult r = solver->Solve();
  const auto left = [&](const ntg::NtgResult& spent) {
    return budget_s > 0.0 ? budget_s - spent.solve_time_s : 0.0;
  };
  const bool time_left = budget_s <= 0.0 || r.solve_time_s < budget_s;
  if (!r.ok() && warm && r.status != ntg::NtgStatus::kTimeLimit && time_left) {
    // One cold retry before reporting a failure.
    cold_guess();
    const ntg::NtgResult failed = r;
    r = solver->Solve(left(failed));
    AddSolve(failed, &r);
    report->warm_started = false;
  } else if (r.ok() && warm && r.cost > cold_check_above && time_left) {
    const ntg::NtgSolver::Snapshot kept = solver->Save();
    cold_guess();
    ntg::NtgResult cold = solver->Solve(left(r));
    report->cold_checked = true;
    AddSolve(r, &cold);
    if (cold.ok() && cold.cost < r.cost) {
      r = std::move(cold);
      report->cold_kept = true;
      report->warm_started = false;
    } else {
      // The warm plan stays; so does the solver's state for the next warm start.
      solver->Restore(kept);
      r.solve_time_s = cold.solve_time_s;
      r.inner_iterations = cold.inner_iterations;
      r.outer_iterations = cold.outer_iterations;
    }
  }
  return r;
}

}  // namespace harrier::fan_problem
