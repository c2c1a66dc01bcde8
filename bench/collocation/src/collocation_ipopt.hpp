#pragma once
// One IpoptApplication kept alive across solves (collocation.hpp): the options of a cold
// and a warm start, the first call through OptimizeTNLP and later ones through
// ReOptimizeTNLP (same structure, reused internals).
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <string>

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

}  // namespace harrier::collocation::internal
