#pragma once
// The ducted fan's problem family in NTG form, written once for every problem that flies
// it (the hover MPC, forward flight, the minimum-time example): outputs (x, z, theta), the
// dynamics row of eq. (20), the input and altitude rows, the time cost, the eliminated
// initial values, and the warm-started solve both MPCs run.
#include <Eigen/Core>
#include <ceres/jet.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <memory>
#include <type_traits>
#include <vector>

#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_flat.hpp"
#include "harrier/ntg/ocp.hpp"
#include "harrier/ntg/solver.hpp"

namespace harrier::fan_problem {

/// The box on the body-frame inputs [N].
struct InputBox {
  double fxb_min_n = 0.0;
  double fxb_max_n = 0.0;
  double fzb_min_n = 0.0;
  double fzb_max_n = 0.0;
};

/// The box of a config with the fields fxb_min_n, fxb_max_n, fzb_min_n, fzb_max_n.
template <typename Config>
InputBox InputBoxOf(const Config& c) {
  return {c.fxb_min_n, c.fxb_max_n, c.fzb_min_n, c.fzb_max_n};
}

/// DuctedFanFromFlat at the last Z it was asked for, shared by a problem's costs and rows:
/// the evaluator calls them at every breakpoint, in turn, at the same Z (and at the same
/// perturbed Z in the curvature's differences), so the second call reuses the first's inputs
/// and residual. Keyed on the whole argument (values and, for Jets, their derivatives), so a
/// hit returns bitwise what the call would. One per problem; the evaluator using it is
/// single-threaded.
class FlatMapMemo {
 public:
  explicit FlatMapMemo(const model::DuctedFanParams& p) : params_(p) {}
  const model::DuctedFanParams& params() const { return params_; }
  /// input (2) and residual of Z; T = double and the Jet of AutoDiffPointFunction are
  /// memoised, other types computed.
  template <typename T>
  void InputsAndResidual(const T* z, T* input, T* residual) {
    if constexpr (std::is_same_v<T, double>) {
      Lookup(&double_, z, input, residual);
    } else if constexpr (std::is_same_v<T, Jet>) {
      Lookup(&jet_, z, input, residual);
    } else {
      model::DuctedFanFromFlat(params_, z, static_cast<T*>(nullptr), input, residual);
    }
  }

 private:
  using Jet = ceres::Jet<double, model::kDuctedFanFlatDim + 1>;
  template <typename T>
  struct Entry {
    bool valid = false;
    T z[model::kDuctedFanFlatDim];
    T input[2];
    T residual;
  };
  static bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
  static bool Same(const Jet& a, const Jet& b) {
    return Same(a.a, b.a) && std::memcmp(a.v.data(), b.v.data(), sizeof(double) * Jet::DIMENSION) == 0;
  }
  template <typename T>
  void Lookup(Entry<T>* e, const T* z, T* input, T* residual) {
    bool hit = e->valid;
    for (int i = 0; hit && i < model::kDuctedFanFlatDim; ++i) hit = Same(e->z[i], z[i]);
    if (!hit) {
      e->valid = false;  // until the values match the key
      model::DuctedFanFromFlat(params_, z, static_cast<T*>(nullptr), e->input, &e->residual);
      std::copy(z, z + model::kDuctedFanFlatDim, e->z);
      e->valid = true;
    }
    input[0] = e->input[0];
    input[1] = e->input[1];
    *residual = e->residual;
  }

  model::DuctedFanParams params_;
  Entry<double> double_;
  Entry<Jet> jet_;
};

/// Outputs (x, z, theta), each on `spline` with derivatives up to 2.
std::vector<ntg::OutputSpec> Outputs(const model::BSplineSpec& spline);

/// Phi / r_f = 0 [N] (the third equation of eq. 20, in the units and scale of the input
/// rows), at the breakpoints only: an equality between them too would leave the spline no
/// freedom.
ntg::PointConstraint DynamicsConstraint(std::shared_ptr<FlatMapMemo> flat);

/// (F_Xb, F_Zb) inside `box`; between the breakpoints too when `also_between`.
ntg::PointConstraint InputConstraint(std::shared_ptr<FlatMapMemo> flat, const InputBox& box,
                                     bool also_between);

/// |z| <= max_excursion_m for the solve's z (relative to the problem's reference altitude),
/// between the breakpoints too.
ntg::PointConstraint AltitudeExcursionConstraint(double max_excursion_m);

/// The final time T as the cost, written as the residual sqrt(2 T) (1/2 r^2 = T).
std::unique_ptr<ntg::PointFunction> TimeCost();

/// x''(0), z''(0), theta''(0) of eq. (20) at x0 under u_prev clamped into `box`: the
/// initial-input tie's values (the previous plan's input between breakpoints may lie just
/// outside the bounds; the nearest admissible one keeps the input rows at t = 0 feasible).
Eigen::Vector3d TiedAccelerations(const model::DuctedFanParams& params, const model::StateVector& x0,
                                  const model::InputVector& u_prev, const InputBox& box);

/// The eliminated initial values of (x, z, theta) at the state x0 (in the solve's
/// coordinates): positions and velocities, theta and theta', and with `tie` (x'', z'') from
/// TiedAccelerations(x0, u_prev, *tie).
std::vector<std::vector<double>> InitialValues(const model::DuctedFanParams& params,
                                               const model::StateVector& x0,
                                               const model::InputVector& u_prev, const InputBox* tie);

/// What a warm-started solve did besides solving.
struct WarmSolveReport {
  bool warm_started = false;  // the returned plan came from the warm start
  bool cold_checked = false;  // a converged warm plan was checked against a cold solve
  bool cold_kept = false;     // ... and the cold plan was kept
};

/// The MPCs' solve: from the warm guess already in `solver` when `warm`, else from
/// cold_guess() (which also resets what the cold start must not keep, e.g. the multipliers).
/// A failed warm solve (not out of time) is retried once from cold inside what is left of
/// `budget_s` (0: none). A converged warm plan costing more than `cold_check_above` is
/// checked against a cold solve in the rest of the budget, and the cheaper kept (the
/// solver's state restored with the warm plan). Times and iterations add up over every
/// solve run.
ntg::NtgResult WarmStartedSolve(ntg::NtgSolver* solver, bool warm,
                                const std::function<void()>& cold_guess, double budget_s,
                                double cold_check_above, WarmSolveReport* report);

}  // namespace harrier::fan_problem
