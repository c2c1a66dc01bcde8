#include "collocation_ipopt.hpp"

#include <IpSolveStatistics.hpp>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>

namespace harrier::collocation {

std::string CollocationOptions::Validate() const {
  auto bad = [](const char* f, double v, const char* rule) {
    return std::string(f) + " = " + std::to_string(v) + ": " + rule;
  };
  if (!(tolerance > 0.0)) return bad("tolerance", tolerance, "must be > 0");
  if (max_iterations < 1) return bad("max_iterations", max_iterations, "must be >= 1");
  if (!(warm_mu_init > 0.0)) return bad("warm_mu_init", warm_mu_init, "must be > 0");
  if (!(warm_bound_push > 0.0)) return bad("warm_bound_push", warm_bound_push, "must be > 0");
  if (print_level < 0 || print_level > 12) return bad("print_level", print_level, "must be in [0, 12]");
  return {};
}

const char* ToString(CollocationStatus status) {
  switch (status) {
    case CollocationStatus::kConverged: return "converged";
    case CollocationStatus::kInfeasible: return "infeasible";
    case CollocationStatus::kMaxIterations: return "max_iterations";
    case CollocationStatus::kFailed: return "failed";
  }
  return "unknown";
}

namespace internal {

IpoptRunner::IpoptRunner(const CollocationOptions& options) : options_(options) {
  const std::string err = options_.Validate();
  if (!err.empty()) throw std::invalid_argument("IpoptRunner(): options." + err);
  app_ = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *app_->Options();
  o.SetIntegerValue("print_level", options_.print_level);
  o.SetStringValue("sb", "yes");  // no banner
  o.SetStringValue("linear_solver", "mumps");
  o.SetNumericValue("tol", options_.tolerance);
  o.SetNumericValue("constr_viol_tol", options_.tolerance);
  o.SetNumericValue("compl_inf_tol", options_.tolerance);
  o.SetIntegerValue("max_iter", options_.max_iterations);
  o.SetStringValue("hessian_approximation", options_.exact_hessian ? "exact" : "limited-memory");
  if (app_->Initialize() != Ipopt::Solve_Succeeded) {
    throw std::invalid_argument("IpoptRunner(): IpoptApplication::Initialize failed");
  }
}

IpoptRun IpoptRunner::Run(const Ipopt::SmartPtr<Ipopt::TNLP>& nlp, bool warm) {
  IpoptRun run;
  Ipopt::OptionsList& o = *app_->Options();
  if (warm) {
    o.SetStringValue("warm_start_init_point", "yes");
    o.SetNumericValue("mu_init", options_.warm_mu_init);
    o.SetNumericValue("warm_start_bound_push", options_.warm_bound_push);
    o.SetNumericValue("warm_start_mult_bound_push", options_.warm_bound_push);
    o.SetNumericValue("warm_start_slack_bound_push", options_.warm_bound_push);
  } else {
    o.SetStringValue("warm_start_init_point", "no");
    o.SetNumericValue("mu_init", 0.1);  // IPOPT's default
  }
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  const auto start = std::chrono::steady_clock::now();
  try {
    status = first_ ? app_->OptimizeTNLP(nlp) : app_->ReOptimizeTNLP(nlp);
    first_ = false;
  } catch (const std::exception& e) {
    run.message = std::string("IPOPT threw: ") + e.what();
  } catch (...) {
    run.message = "IPOPT threw";
  }
  run.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (Ipopt::IsValid(app_->Statistics())) run.iterations = app_->Statistics()->IterationCount();
  switch (status) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      run.status = CollocationStatus::kConverged;
      break;
    case Ipopt::Infeasible_Problem_Detected:
      run.status = CollocationStatus::kInfeasible;
      break;
    case Ipopt::Maximum_Iterations_Exceeded:
      run.status = CollocationStatus::kMaxIterations;
      break;
    default:
      run.status = CollocationStatus::kFailed;
      break;
  }
  if (run.message.empty()) run.message = "IPOPT return status " + std::to_string(static_cast<int>(status));
  return run;
}

}  // namespace internal
}  // namespace harrier::collocation
