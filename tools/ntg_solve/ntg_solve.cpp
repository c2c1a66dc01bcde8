// ntg_solve: solve one NTG problem described in a protobuf text file
// (schema tools/ntg_solve/ntg_problem.proto, examples in tools/ntg_solve/problems/) and print ONE
// JSON object on stdout: formulation, status, cost, max violation, iterations, solve time, horizon
// and the B-spline of every output (numbers exact; a non-finite one, e.g. the cost of a
// diverged solve, is null). --csv FILE writes sampled states and inputs.
//
// Exit status: 0 converged; 1 bad usage, bad file (file:line:column: field: rule) or a
// problem the library refuses; 2 the solver did not converge (e.g. an infeasible problem;
// the JSON is still printed, with its status). Never throws out of main.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/examples/min_time.hpp"
#include "harrier/examples/pvtol_flat.hpp"
#include "harrier/examples/van_der_pol.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/ducted_fan_flat.hpp"
#include "harrier/model/pvtol.hpp"
#include "harrier/ntg/solver.hpp"
#include "harrier/planner/hover_mpc.hpp"
#include "harrier/config/json_file.hpp"
#include "ntg_problem.pb.h"

namespace harrier::planner {
namespace {

/// What every formulation hands back to the printer.
struct Outcome {
  std::string formulation;
  ntg::NtgStatus status = ntg::NtgStatus::kInvalidInput;
  std::string message;
  double cost = 0.0;
  double max_violation = 0.0;
  int iterations = 0;  // inner (Levenberg-Marquardt) iterations over all outer rounds
  int outer_iterations = 0;
  double solve_time_s = 0.0;
  model::SplineTrajectory trajectory;
  std::vector<std::string> output_names;
  std::vector<std::string> csv_columns;              // after t_s
  std::function<std::vector<double>(double)> sample;  // row at trajectory time t
};

void FillFrom(const ntg::NtgResult& r, Outcome* out) {
  out->status = r.status;
  out->message = r.message;
  out->cost = r.cost;
  out->max_violation = r.max_violation;
  out->iterations = r.inner_iterations;
  out->outer_iterations = r.outer_iterations;
  out->solve_time_s = r.solve_time_s;
  out->trajectory = r.trajectory;
}

model::BSplineSpec SplineOr(bool has, const config::Spline& s, const model::BSplineSpec& fallback) {
  if (!has) return fallback;
  return {static_cast<int>(s.order()), static_cast<int>(s.intervals()),
          static_cast<int>(s.multiplicity())};
}

// The collocation fields every formulation shares: breakpoints and spline shape.
template <typename Message, typename Config>
void CollocationFrom(const Message& c, Config* cfg) {
  if (c.has_num_breakpoints()) cfg->num_breakpoints = static_cast<int>(c.num_breakpoints());
  cfg->spline = SplineOr(c.has_spline(), c.spline(), cfg->spline);
}

ntg::NtgOptions SolverFrom(const config::NtgProblem& p, const std::string& path) {
  ntg::NtgOptions o;
  if (!p.has_solver()) return o;
  const config::Solver& s = p.solver();
  if (s.has_constraint_tolerance()) o.constraint_tolerance = s.constraint_tolerance();
  if (s.has_initial_penalty()) o.initial_penalty = s.initial_penalty();
  if (s.has_max_outer_iterations()) o.max_outer_iterations = static_cast<int>(s.max_outer_iterations());
  if (s.has_max_inner_iterations()) o.max_inner_iterations = static_cast<int>(s.max_inner_iterations());
  if (s.has_max_solve_time_s()) o.max_solve_time_s = s.max_solve_time_s();
  if (s.has_cold_start_al_tolerance()) o.sqp_cold_start_al_tolerance = s.cold_start_al_tolerance();
  if (s.has_backend()) {
    if (s.backend() == "sqp") {
      o.backend = ntg::NtgBackend::kSqp;
    } else if (s.backend() == "tiny") {
      o.backend = ntg::NtgBackend::kTinySolver;
    } else if (s.backend() == "ceres") {
      o.backend = ntg::NtgBackend::kCeresProblem;
    } else {
      throw config::ConfigError("invalid configuration:\n" + path + ": field 'solver.backend' = \"" +
                                  s.backend() + "\": must be \"sqp\", \"tiny\" or \"ceres\"\n");
    }
  }
  if (o.max_penalty < o.initial_penalty) o.max_penalty = o.initial_penalty;
  return o;
}

std::vector<double> DuctedFanRow(const model::DuctedFanParams& params, const model::SplineTrajectory& traj,
                                 double t) {
  const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(params, traj, t);
  std::vector<double> row(d.state.data(), d.state.data() + 6);
  row.push_back(d.input(0));
  row.push_back(d.input(1));
  row.push_back(d.dynamics_residual_n_m);
  return row;
}

// One cold NTG solve of `problem` from `guess`: the outcome of `formulation`.
Outcome SolveFrom(ntg::OcpProblem problem, const std::vector<Eigen::VectorXd>& guess,
                  const ntg::NtgOptions& options, const char* formulation) {
  ntg::NtgSolver solver(std::move(problem), options);
  solver.SetGuess(guess);
  Outcome out;
  out.formulation = formulation;
  FillFrom(solver.Solve(), &out);
  return out;
}

const std::vector<std::string> kDuctedFanColumns = {
    "x_m", "z_m", "theta_rad", "x_dot_m_s", "z_dot_m_s", "theta_dot_rad_s", "f_xb_n", "f_zb_n",
    "phi_residual_n_m"};

// A ducted fan trajectory's outputs (x, z, theta) and its CSV rows: state, input, residual.
void DuctedFanOutputs(const model::DuctedFanParams& params, Outcome* out) {
  out->output_names = {"x", "z", "theta"};
  out->csv_columns = kDuctedFanColumns;
  const model::SplineTrajectory traj = out->trajectory;
  out->sample = [traj, params](double t) { return DuctedFanRow(params, traj, t); };
}

Outcome SolveVanDerPol(const config::VanDerPol& c, const ntg::NtgOptions& options) {
  examples::VanDerPolConfig cfg;
  if (c.has_horizon_s()) cfg.horizon_s = c.horizon_s();
  CollocationFrom(c, &cfg);
  if (c.has_x1_0()) cfg.x1_0 = c.x1_0();
  if (c.has_x2_0()) cfg.x2_0 = c.x2_0();
  if (c.has_final_a1()) cfg.final_a1 = c.final_a1();
  if (c.has_final_a2()) cfg.final_a2 = c.final_a2();
  if (c.has_final_b()) cfg.final_b = c.final_b();
  Outcome out = SolveFrom(examples::MakeVanDerPolProblem(cfg), examples::VanDerPolGuess(cfg),
                          options, "van_der_pol");
  out.output_names = {"x1"};
  out.csv_columns = {"x1", "x2", "u"};
  const model::SplineTrajectory traj = out.trajectory;
  out.sample = [traj](double t) {
    const Eigen::VectorXd z = traj.EvaluateFlat(t, {2});
    double x[2], u[1];
    examples::VanDerPolFromFlat(z.data(), x, u);
    return std::vector<double>{x[0], x[1], u[0]};
  };
  return out;
}

Outcome SolvePvtol(const config::PvtolPointToPoint& c, const ntg::NtgOptions& options) {
  examples::PvtolPointToPointConfig cfg;
  if (c.has_params()) {
    const config::Pvtol& p = c.params();
    if (p.has_mass_kg()) cfg.params.mass_kg = p.mass_kg();
    if (p.has_inertia_kg_m2()) cfg.params.inertia_kg_m2 = p.inertia_kg_m2();
    if (p.has_r_m()) cfg.params.r_m = p.r_m();
    if (p.has_g_m_s2()) cfg.params.g_m_s2 = p.g_m_s2();
  }
  if (c.has_x0_m()) cfg.x0_m = c.x0_m();
  if (c.has_y0_m()) cfg.y0_m = c.y0_m();
  if (c.has_xf_m()) cfg.xf_m = c.xf_m();
  if (c.has_yf_m()) cfg.yf_m = c.yf_m();
  if (c.has_horizon_s()) cfg.horizon_s = c.horizon_s();
  CollocationFrom(c, &cfg);
  cfg.q_diag = config::VectorOr<6>(c.q_diag(), cfg.q_diag);
  cfg.r_diag = config::VectorOr<2>(c.r_diag(), cfg.r_diag);
  cfg.u_lower = config::VectorOr<2>(c.u_lower(), cfg.u_lower);
  cfg.u_upper = config::VectorOr<2>(c.u_upper(), cfg.u_upper);
  Outcome out = SolveFrom(examples::MakePvtolPointToPoint(cfg), examples::PvtolLinearGuess(cfg),
                          options, "pvtol_point_to_point");
  out.output_names = {"z1", "z2"};
  out.csv_columns = {"x_m", "y_m", "theta_rad", "x_dot_m_s", "y_dot_m_s", "theta_dot_rad_s",
                     "f1_n", "f2_n"};
  const model::SplineTrajectory traj = out.trajectory;
  const model::PvtolParams params = cfg.params;
  out.sample = [traj, params](double t) {
    const Eigen::VectorXd z = traj.EvaluateFlat(t, {4, 4});
    double x[6], u[2];
    examples::PvtolFromFlat(params, z.data(), x, u);
    return std::vector<double>{x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1]};
  };
  return out;
}

Outcome SolveHoverMpc(const config::HoverMpc& c, const ntg::NtgOptions& options) {
  HoverMpcConfig cfg;
  if (c.has_fan()) cfg.params = config::FromConfig(c.fan());
  if (c.has_horizon_s()) cfg.horizon_s = c.horizon_s();
  CollocationFrom(c, &cfg);
  cfg.q_diag = config::VectorOr<6>(c.q_diag(), cfg.q_diag);
  cfg.r_diag = config::VectorOr<2>(c.r_diag(), cfg.r_diag);
  if (c.has_clf_gamma()) cfg.clf_gamma = c.clf_gamma();
  if (c.has_fxb_min_n()) cfg.fxb_min_n = c.fxb_min_n();
  if (c.has_fxb_max_n()) cfg.fxb_max_n = c.fxb_max_n();
  if (c.has_tie_initial_input()) cfg.tie_initial_input = c.tie_initial_input();
  cfg.solver = options;
  HoverMpc planner(cfg);
  const model::StateVector x0 = config::VectorOr<6>(c.initial_state(), model::StateVector::Zero().eval());
  const model::InputVector u_prev =
      config::VectorOr<2>(c.previous_input(), model::DuctedFan(cfg.params).HoverInput());
  const PlannerSolution sol = planner.Solve(0.0, x0, u_prev, {c.target_x_m(), c.target_z_m()});
  Outcome out;
  out.formulation = "hover_mpc";
  out.status = sol.status;
  out.message = sol.message;
  out.cost = sol.cost;
  out.max_violation = sol.max_violation;
  out.iterations = sol.iterations;
  out.outer_iterations = sol.outer_iterations;
  out.solve_time_s = sol.solve_time_s;
  out.trajectory = sol.trajectory;
  DuctedFanOutputs(cfg.params, &out);
  return out;
}

Outcome SolveMinTime(const config::MinTime& c, const ntg::NtgOptions& options) {
  examples::MinTimeConfig cfg;
  if (c.has_fan()) cfg.params = config::FromConfig(c.fan());
  if (c.has_x0_m()) cfg.x0_m = c.x0_m();
  if (c.has_z0_m()) cfg.z0_m = c.z0_m();
  if (c.has_xf_m()) cfg.xf_m = c.xf_m();
  if (c.has_zf_m()) cfg.zf_m = c.zf_m();
  if (c.has_horizon_guess_s()) cfg.horizon_guess_s = c.horizon_guess_s();
  CollocationFrom(c, &cfg);
  if (c.has_fxb_min_n()) cfg.fxb_min_n = c.fxb_min_n();
  if (c.has_fxb_max_n()) cfg.fxb_max_n = c.fxb_max_n();
  if (c.has_fzb_min_n()) cfg.fzb_min_n = c.fzb_min_n();
  if (c.has_fzb_max_n()) cfg.fzb_max_n = c.fzb_max_n();
  Outcome out = SolveFrom(examples::MakeMinTimeProblem(cfg), examples::MinTimeLinearGuess(cfg),
                          options, "min_time");
  DuctedFanOutputs(cfg.params, &out);
  return out;
}

// Numbers are written exactly (shortest text that reads back to the same double);
// non-finite ones as null, JSON having no NaN or infinity.
config::Json ToJson(const std::string& problem_path, const Outcome& o) {
  config::Json j;
  j["problem"] = problem_path;
  j["formulation"] = o.formulation;
  j["status"] = ToString(o.status);
  j["converged"] = o.status == ntg::NtgStatus::kConverged;
  j["message"] = o.message;
  j["cost"] = o.cost;
  j["max_violation"] = o.max_violation;
  j["iterations"] = o.iterations;
  j["outer_iterations"] = o.outer_iterations;
  j["solve_time_s"] = o.solve_time_s;
  j["horizon_s"] = o.trajectory.horizon_s;
  j["outputs"] = config::Json::array();
  for (size_t k = 0; k < o.trajectory.outputs.size(); ++k) {
    const model::SplineOutput& s = o.trajectory.outputs[k];
    const std::string name = k < o.output_names.size() ? o.output_names[k] : std::to_string(k);
    const std::vector<double> coeffs(s.coefficients.data(),
                                     s.coefficients.data() + s.coefficients.size());
    j["outputs"].push_back(
        {{"name", name}, {"order", s.order}, {"knots_s", s.knots_s}, {"coefficients", coeffs}});
  }
  return j;
}

void WriteCsv(const std::string& path, const Outcome& o, int samples) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot open --csv file '" + path + "' for writing");
  f << "t_s";
  for (const auto& c : o.csv_columns) f << "," << c;
  f << "\n";
  const double horizon = o.trajectory.horizon_s;
  char buf[32];
  for (int i = 0; i < samples; ++i) {
    const double t = horizon * i / (samples - 1);
    std::snprintf(buf, sizeof(buf), "%.9g", t);
    f << buf;
    for (double v : o.sample(t)) {
      std::snprintf(buf, sizeof(buf), "%.12g", v);
      f << "," << buf;
    }
    f << "\n";
  }
  if (!f) throw std::runtime_error("writing --csv file '" + path + "' failed");
}

int Run(int argc, char** argv) {
  CLI::App app{
      "Solve an NTG optimal control problem described in a protobuf text file "
      "(tools/ntg_solve/ntg_problem.proto) and print one JSON object (non-finite numbers "
      "as null)."};
  std::string problem_path;
  std::string csv_path;
  int samples = 101;
  app.add_option("problem", problem_path, "problem file (.pbtxt)")->required();
  app.add_option("--csv", csv_path, "write sampled states and inputs to this CSV file");
  app.add_option("--samples", samples, "CSV rows, uniform over [0, T] (default 101)")
      ->check(CLI::Range(2, 1000000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 1;
  }

  Outcome outcome;
  try {
    const auto problem = config::LoadConfigOrThrow<config::NtgProblem>(problem_path);
    const ntg::NtgOptions options = SolverFrom(problem, problem_path);
    switch (problem.formulation_case()) {
      case config::NtgProblem::kVanDerPol:
        outcome = SolveVanDerPol(problem.van_der_pol(), options);
        break;
      case config::NtgProblem::kPvtolPointToPoint:
        outcome = SolvePvtol(problem.pvtol_point_to_point(), options);
        break;
      case config::NtgProblem::kHoverMpc:
        outcome = SolveHoverMpc(problem.hover_mpc(), options);
        break;
      case config::NtgProblem::kMinTime:
        outcome = SolveMinTime(problem.min_time(), options);
        break;
      case config::NtgProblem::FORMULATION_NOT_SET:
        std::fprintf(stderr,
                     "ntg_solve: invalid configuration:\n%s: one formulation is required: "
                     "van_der_pol, pvtol_point_to_point, hover_mpc or min_time\n",
                     problem_path.c_str());
        return 1;
    }
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "ntg_solve: %s", e.what());
    return 1;
  } catch (const std::invalid_argument& e) {
    // The library refused the problem (e.g. spline multiplicity >= order).
    std::fprintf(stderr, "ntg_solve: %s: invalid problem: %s\n", problem_path.c_str(), e.what());
    return 1;
  }
  std::fputs(config::JsonText(ToJson(problem_path, outcome)).c_str(), stdout);
  std::fflush(stdout);
  if (!csv_path.empty() && !outcome.trajectory.outputs.empty()) WriteCsv(csv_path, outcome, samples);
  if (outcome.status != ntg::NtgStatus::kConverged) {
    std::fprintf(stderr, "ntg_solve: %s: not solved: status %s, max violation %.3g: %s\n",
                 problem_path.c_str(), ToString(outcome.status), outcome.max_violation,
                 outcome.message.c_str());
    return 2;
  }
  return 0;
}

}  // namespace
}  // namespace harrier::planner

int main(int argc, char** argv) {
  try {
    return harrier::planner::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ntg_solve: %s\n", e.what());
    return 1;
  }
}
