#pragma once
// One IpoptApplication kept alive across solves (collocation.hpp): the options of a cold
// and a warm start, the first call through OptimizeTNLP and later ones through
// ReOptimizeTNLP (same structure, reused internals).
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <string>

#include <Eigen/Core>

#include "harrier/collocation/collocation.hpp"

namespace harrier::collocation::internal {

struct IpoptRun {
  CollocationStatus status = CollocationStatus::kFailed;
  std::string message;
  int iterations = 0;
  double solve_time_s = 0.0;
};

class IpoptRunner {
 public:
  /// Throws std::invalid_argument when the options are invalid or IPOPT fails to start.
  explicit IpoptRunner(const CollocationOptions& options);
  /// Never throws.
  IpoptRun Run(const Ipopt::SmartPtr<Ipopt::TNLP>& nlp, bool warm);

 private:
  CollocationOptions options_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  bool first_ = true;
};

/// The result of a run of `nlp` (a CollocationNlp): its status, and the states (plus
/// state_offset, the shift of a target-relative problem) and inputs at the nodes; zero
/// trajectories when the run left no iterate.
template <typename Nlp>
CollocationResult ResultFrom(const IpoptRun& run, const Nlp& nlp,
                             const Eigen::VectorXd& state_offset) {
  CollocationResult r;
  r.status = run.status;
  r.message = run.message;
  r.iterations = run.iterations;
  r.solve_time_s = run.solve_time_s;
  r.cost = nlp.objective;
  r.max_violation = nlp.max_violation;
  const int n = nlp.num_nodes();
  const bool have = nlp.w.size() == nlp.NumVariables();
  r.horizon_s = have ? nlp.Horizon(nlp.w.data()) : nlp.horizon_s;
  r.times_s = Eigen::VectorXd::LinSpaced(n, 0.0, r.horizon_s);
  r.states = Eigen::MatrixXd::Zero(n, Nlp::kNx);
  r.inputs = Eigen::MatrixXd::Zero(n, Nlp::kNu);
  for (int i = 0; i < n && have; ++i) {
    r.states.row(i) = (nlp.w.template segment<Nlp::kNx>(i * Nlp::kNode) + state_offset).transpose();
    r.inputs.row(i) = nlp.w.template segment<Nlp::kNu>(i * Nlp::kNode + Nlp::kNx).transpose();
  }
  return r;
}

}  // namespace harrier::collocation::internal
