#pragma once
// Internal: residuals and Jacobian of the NTG least-squares transcription (see
// solver.hpp for the residual layout). Not thread-safe (mutable scratch); one
// evaluator per solver. Construction (evaluator_setup.cpp) transcribes the problem,
// probes its structure and sizes the evaluation's scratch; evaluation is evaluator.cpp.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "harrier/model/spline_trajectory.hpp"
#include "harrier/ntg/ocp.hpp"

namespace harrier::ntg {

/// The augmented Lagrangian's multipliers (one per constraint row) and penalty, owned by
/// its back end (augmented_lagrangian.hpp): with them the constraint rows are the PHR
/// residuals, without them the raw constraint values g.
struct AlMultipliers {
  Eigen::VectorXd lambda;
  double mu = 10.0;
};

class NtgEvaluator final {
 public:
  /// problem must have passed Validate().
  explicit NtgEvaluator(OcpProblem problem);

  /// The raw transcription (constraint rows hold g and dg/dv: the SQP back end's
  /// evaluation). residuals: NumResiduals(); jacobian (may be null): column-major
  /// NumResiduals() x NumVariables(). initial_jacobian (may be null; needs jacobian):
  /// column-major NumResiduals() x NumInitialValues(), d residuals / d the eliminated
  /// initial values (output by output, derivative 0 first) at a fixed horizon (the log T
  /// column's share is not included).
  bool EvaluateColMajor(const double* v, double* residuals, double* jacobian,
                        double* initial_jacobian = nullptr) const {
    return EvaluateRows(v, nullptr, residuals, jacobian, initial_jacobian);
  }
  /// As EvaluateColMajor(), with the constraint rows the augmented Lagrangian's residuals
  /// for `al` (cost rows unchanged).
  bool EvaluateAugmented(const double* v, const AlMultipliers& al, double* residuals,
                         double* jacobian) const {
    return EvaluateRows(v, &al, residuals, jacobian, nullptr);
  }
  /// The eliminated initial values of every output, concatenated.
  int NumInitialValues() const { return num_initial_values_; }
  Eigen::VectorXd InitialValues() const;

  int NumResiduals() const { return num_residuals_; }
  int NumVariables() const { return num_variables_; }
  int NumConstraintRows() const { return num_constraint_rows_; }
  const OcpProblem& problem() const { return problem_; }

  double Horizon(const double* v) const;
  std::vector<Eigen::VectorXd> FullCoefficients(const double* v) const;
  /// Writes the free entries of v from full coefficients (and log T when free).
  void SetVariablesFromCoefficients(const std::vector<Eigen::VectorXd>& c, double horizon_s,
                                    double* v) const;
  model::SplineTrajectory Trajectory(const double* v) const;

  /// Cost J (constraints excluded), max bound violation and the multiplier estimates
  /// lambda_new = v_u + v_l of `al` at v.
  bool Stats(const double* v, const AlMultipliers& al, double* cost, double* max_violation,
             Eigen::VectorXd* lambda_new) const;

  bool SetInitialValues(int output, const std::vector<double>& values);
  bool SetFinalValues(int output, const std::vector<double>& values);
  void SetFixedHorizon(double horizon_s) { fixed_horizon_s_ = horizon_s; }
  double fixed_horizon_s() const { return fixed_horizon_s_; }

  /// Least-squares refit used by the time shift: c_new = pinv * samples.
  Eigen::VectorXd RefitShifted(int output, const model::SplineTrajectory& old, double dt_s,
                               double new_horizon_s) const;

  /// Second-order part of the Hessian of the Lagrangian 1/2|r|^2 + multipliers' g over the
  /// coefficient variables (n x n; the log T row and column are left zero):
  ///   S = sum_i B_i' [ sum_costs w_i^2 sum_j r_j d2r_j/dZ2 + sum_rows lambda_k d2g_k/dZ2 ] B_i
  /// with B_i = dZ(t_i)/dv; the Z-space second derivatives by forward differences of the
  /// analytic Z-Jacobians: per term and breakpoint, 1 + one evaluation per flat entry the
  /// term is nonlinear in (structure()).
  bool LagrangianCurvature(const double* v, const Eigen::VectorXd& multipliers,
                           Eigen::MatrixXd* s) const;
  /// Residuals before the first constraint row (the cost part of r).
  int NumCostResiduals() const { return num_residuals_ - num_constraint_rows_; }
  /// Bounds of every constraint row, in row order (lower == upper for an equality).
  void ConstraintBounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const;

  /// The structure found at construction (see FindNonlinearEntries): per problem function,
  /// in the order initial cost, integrated cost, final cost, initial, trajectory and final
  /// constraints, its name ("trajectory_constraints[1]") and the flat entries it is
  /// nonlinear in. `hint_error` is empty unless a function's NonlinearFlatMask() clears an
  /// entry its Jacobian was seen to move with.
  struct FunctionStructure {
    const PointFunction* function = nullptr;
    std::string name;
    std::vector<char> nonlinear;  // per flat entry
    bool probed = false;          // false: every probe failed, every entry assumed nonlinear
  };
  const std::vector<FunctionStructure>& structure() const { return structure_; }
  const std::string& hint_error() const { return hint_error_; }

 private:
  enum class Kind { kCost, kQuadratureCost, kConstraint };
  struct Term {
    const PointFunction* function;
    Kind kind;
    int residual_offset;
    int row_offset;  // into the constraint rows (constraints only)
    const Eigen::VectorXd* lower;
    const Eigen::VectorXd* upper;
    const std::vector<char>* nonlinear;  // the function's entry in structure_
    bool curved = false;         // nonlinear in some entry
    int point_value_offset = 0;  // its values' offset among its point's terms
  };

  // Construction (evaluator_setup.cpp), in this order.
  // Transcription: the evaluation points (returned: which are breakpoints), each output's
  // coefficients and variables, the basis at every point.
  std::vector<bool> LayOutPoints();
  void LayOutOutput(int j, int* var);
  void TabulateBases();
  // Structure probe: the coefficients that reach each point, the flat entries each
  // function is nonlinear in.
  void ProbeBands();
  void ProbeNonlinearity();
  // Transcription: the residual rows, costs first, then the constraint rows.
  void LayOutResiduals(const std::vector<bool>& is_breakpoint);
  // Evaluation setup: per-term offsets and the scratch sized for the largest term.
  void SetUpEvaluation();

  /// Residuals (and Jacobians) with the constraint rows g (al null) or the augmented
  /// Lagrangian's residuals for al.
  bool EvaluateRows(const double* v, const AlMultipliers* al, double* residuals, double* jacobian,
                    double* initial_jacobian) const;
  void FillFixedCoefficients(double horizon_s, std::vector<Eigen::VectorXd>* c,
                             std::vector<Eigen::VectorXd>* dc_dlogt) const;

  OcpProblem problem_;
  int num_outputs_ = 0;
  int num_flat_ = 0;
  int num_variables_ = 0;
  int num_residuals_ = 0;
  int num_constraint_rows_ = 0;
  int num_initial_values_ = 0;
  std::vector<int> initial_offset_;  // output j's first column in initial_jacobian
  double fixed_horizon_s_ = 1.0;
  std::vector<int> flat_output_;  // the output of each flat entry
  std::vector<int> flat_offset_, max_der_, num_coef_, var_offset_, num_free_, r0_, r1_;
  std::vector<std::vector<double>> knots_;
  std::vector<std::vector<int>> free_index_;
  std::vector<Eigen::MatrixXd> l0_inv_, l1_inv_;
  std::vector<Eigen::VectorXd> init_values_, final_values_;
  std::vector<double> s_, quad_w_;
  // basis_[i][j]: (d_j + 1) x p_j at breakpoint i; basis_free_[i][j]: its free columns.
  // Row-major: the flat vector takes row d of basis_[i][j] times c_j (contiguous rows).
  std::vector<std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>> basis_;
  std::vector<std::vector<Eigen::MatrixXd>> basis_free_;
  // basis_initial_[i][j]: (d_j + 1) x r0_j, the basis at point i over the coefficients the
  // initial values fix, times l0_inv_ (d Z_j(s_i) / d a_j, a_d = T^d z^(d)(0)).
  std::vector<std::vector<Eigen::MatrixXd>> basis_initial_;
  std::vector<std::vector<Term>> terms_;  // per breakpoint
  std::vector<FunctionStructure> structure_;
  std::string hint_error_;
  // band_[i][j]: the free coefficients of output j that reach point i (a B-spline point
  // depends on at most `order` neighbouring coefficients), as [first, first + count).
  struct Band {
    int first = 0;
    int count = 0;
  };
  std::vector<std::vector<Band>> band_;
  std::vector<Eigen::MatrixXd> shift_pinv_;
  std::vector<Eigen::VectorXd> shift_grid_;

  // Scratch.
  mutable std::vector<Eigen::VectorXd> c_, dc_;
  mutable Eigen::VectorXd z_, dz_dlogt_;
  // Per-term views (Eigen::Map) of buffers sized for the largest term: terms differ in
  // size, and resizing per term would allocate per term and point.
  mutable std::vector<double> values_buf_, row_scale_buf_, dval_buf_, jf_buf_, jz_buf_;
  mutable std::vector<double> inv_pow_;
  mutable Eigen::VectorXd fill_a_, fill_da_;  // FillFixedCoefficients scratch
  mutable std::vector<Eigen::VectorXd> gamma_terms_;  // LagrangianCurvature: per-term base
  mutable Eigen::VectorXd gamma_t_;
  // LagrangianCurvature's scratch.
  mutable Eigen::MatrixXd curv_bz_, curv_hz_;
  mutable Eigen::VectorXd curv_zp_;
  mutable std::vector<double> curv_weights_;
  mutable std::vector<int> curv_differenced_;
  mutable std::vector<size_t> curv_curved_;
  mutable std::vector<char> curv_any_nonlinear_;
};

}  // namespace harrier::ntg
