#pragma once
// Optimal control problem in NTG form (paper eq. 10, 13, 14, 19), written over the flat
// (or partially flat) outputs z_j and their time derivatives:
//
//   min   phi_0(Z(0))  +  int_0^T L(Z(t)) dt  +  phi_f(Z(T))                (eq. 10)
//   s.t.  lb_0 <= psi_0(Z(0)) <= ub_0                                        (eq. 13)
//         lb_t <= S(Z(t_i)) <= ub_t      at every breakpoint t_i
//         lb_f <= psi_f(Z(T)) <= ub_f
//         Phi(Z(t_i)) = 0                (partially flat residual, eq. 18-19: an
//                                         equality trajectory constraint)
//
// Z is the "flat vector" at one time: for each output j in order, z_j, z_j', ...,
// z_j^(d_j) [physical time derivatives], so NumFlat() = sum_j (d_j + 1). Every function
// below is a PointFunction of (Z, T); costs are squared residuals, cost = 1/2 |r(Z, T)|^2
// (so Gauss-Newton/LM solvers use them directly), and the integral is approximated by
// the trapezoidal rule over the breakpoints (docs/ntg.md).
//
// Initial and final values of z_j^(0..r-1) can also be given directly; the solver then
// eliminates the first (last) r coefficients of output j, so those conditions hold
// exactly (clamped spline: derivative d at an end depends only on the d + 1 end
// coefficients).
#include <ceres/jet.h>

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "harrier/model/bspline.hpp"

namespace harrier::ntg {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// One output: its spline and the highest time derivative the problem uses.
struct OutputSpec {
  model::BSplineSpec spline;
  int max_derivative = 2;
};

/// A vector function of (Z, T) with its Jacobian.
class PointFunction {
 public:
  virtual ~PointFunction() = default;
  virtual int NumValues() const = 0;
  virtual int NumFlat() const = 0;
  /// values: NumValues(). jacobian (may be null): row-major NumValues() x (NumFlat() + 1),
  /// the last column is d/dT. Returns false on a numerical failure.
  virtual bool Evaluate(const double* z, double horizon_s, double* values,
                        double* jacobian) const = 0;
  /// Optional hint. Bit i set: flat entry i may have second derivatives; a clear bit
  /// claims that no Jacobian entry depends on entry i (it enters only as c z_i, added to
  /// terms without it: z_0 z_1 is affine in z_0 but needs both bits). The solver finds
  /// the structure itself (FindNonlinearEntries) and refuses a problem whose hint clears
  /// an entry it finds nonlinear; a set bit is no promise. Default: no claim.
  virtual uint64_t NonlinearFlatMask() const { return ~uint64_t{0}; }
};

/// The flat entries f is nonlinear in, learned from f itself: at a few probe points
/// around `center` (NumFlat() values), entry k is nonlinear when moving it by
/// 0.3 (1 + |z_k|) changes any entry of f's Jacobian by more than 1e-9 of its size
/// (exact rounding aside, the Jacobian of a function affine in z_k does not move with
/// it). Writes one flag per entry; false (and every flag set) when f failed at every
/// probe. A nonlinearity confined to a region no probe reaches (a branch on z_k > 10)
/// is not seen: its entries should then be declared by NonlinearFlatMask().
bool FindNonlinearEntries(const PointFunction& f, double horizon_s, const Eigen::VectorXd& center,
                          std::vector<char>* nonlinear);

/// Forward-mode automatic differentiation of a functor
///   template <typename T> bool operator()(const T* z, const T& horizon_s, T* values) const;
template <typename Functor, int kNumValues, int kNumFlat>
class AutoDiffPointFunction final : public PointFunction {
 public:
  explicit AutoDiffPointFunction(Functor functor, uint64_t nonlinear_mask = ~uint64_t{0})
      : functor_(std::move(functor)), nonlinear_mask_(nonlinear_mask) {}
  int NumValues() const override { return kNumValues; }
  uint64_t NonlinearFlatMask() const override { return nonlinear_mask_; }
  int NumFlat() const override { return kNumFlat; }
  bool Evaluate(const double* z, double horizon_s, double* values,
                double* jacobian) const override {
    if (jacobian == nullptr) return functor_(z, horizon_s, values);
    using Jet = ceres::Jet<double, kNumFlat + 1>;
    Jet zj[kNumFlat];
    for (int i = 0; i < kNumFlat; ++i) zj[i] = Jet(z[i], i);
    const Jet tj(horizon_s, kNumFlat);
    Jet vj[kNumValues];
    if (!functor_(zj, tj, vj)) return false;
    for (int r = 0; r < kNumValues; ++r) {
      values[r] = vj[r].a;
      for (int c = 0; c <= kNumFlat; ++c) jacobian[r * (kNumFlat + 1) + c] = vj[r].v[c];
    }
    return true;
  }

 private:
  Functor functor_;
  uint64_t nonlinear_mask_;
};

template <int kNumValues, int kNumFlat, typename Functor>
std::unique_ptr<PointFunction> MakeAutoDiffPointFunction(Functor functor,
                                                         uint64_t nonlinear_mask = ~uint64_t{0}) {
  return std::make_unique<AutoDiffPointFunction<Functor, kNumValues, kNumFlat>>(
      std::move(functor), nonlinear_mask);
}

/// values = A Z + b T + c (a linear constraint or cost residual).
class LinearPointFunction final : public PointFunction {
 public:
  LinearPointFunction(Eigen::MatrixXd a, Eigen::VectorXd b, Eigen::VectorXd c);
  int NumValues() const override { return static_cast<int>(a_.rows()); }
  int NumFlat() const override { return static_cast<int>(a_.cols()); }
  bool Evaluate(const double* z, double horizon_s, double* values,
                double* jacobian) const override;
  uint64_t NonlinearFlatMask() const override { return 0; }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_, c_;
};

/// lower <= function(Z, T) <= upper; +-kInf for a missing side, lower == upper for
/// an equality.
struct PointConstraint {
  std::unique_ptr<PointFunction> function;
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;
  // Also at the OcpProblem's intermediate points (trajectory constraints only). For
  // inequalities that must hold along the path, not only at the breakpoints: each extra
  // point adds rows but, unlike a breakpoint, no cost term.
  bool also_between = false;
};

struct OcpProblem {
  std::vector<OutputSpec> outputs;
  int num_breakpoints = 16;  // uniform over [0, T], both ends included
  // Evaluation points between neighbouring breakpoints for also_between constraints.
  int intermediate_points = 0;
  double horizon_s = 1.0;    // T; the initial guess when free_final_time
  bool free_final_time = false;

  /// Per output (empty = none): z_j^(0..r-1) at t = 0 and at t = T, met exactly.
  std::vector<std::vector<double>> initial_values;
  std::vector<std::vector<double>> final_values;

  std::unique_ptr<PointFunction> initial_cost;     // phi_0 residuals, may be null
  std::unique_ptr<PointFunction> integrated_cost;  // L residuals, may be null
  std::unique_ptr<PointFunction> final_cost;       // phi_f residuals, may be null
  std::vector<PointConstraint> initial_constraints;
  std::vector<PointConstraint> trajectory_constraints;
  std::vector<PointConstraint> final_constraints;

  int NumFlat() const;
  /// Offset of output j's block in Z.
  int FlatOffset(int output) const;
  /// Empty when valid, else "field = value: rule" for the first problem found.
  std::string Validate() const;
};

}  // namespace harrier::ntg
