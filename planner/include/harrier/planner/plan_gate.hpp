#pragma once
// What stands between a planner's solve and its publication, in hover and in forward flight
// alike: the estimate's age before the solve, and after it an injected failure (the failover
// tests' fault) or the publish check (CheckPlan, then the process's conversion).
#include <cstdint>
#include <functional>
#include <string>

#include "harrier/planner/hover_mpc.hpp"

namespace harrier::planner {

/// May the solved plan go out? (the process converts it to its message here). False with
/// *error set fails the solve.
using PublishCheck = std::function<bool(const PlannerSolution&, std::string* error)>;

/// The estimate sampled at sample_time_ns is older than max_age_ns at now_ns: not solved.
inline bool TooOld(int64_t sample_time_ns, int64_t now_ns, int64_t max_age_ns) {
  return now_ns - sample_time_ns > max_age_ns;
}

/// Fails `s` (kNumericalFailure, the reason as its message) when failures are injected, or
/// when it converged and `check` (when set, and not `passed` already) refuses it. True when
/// `s` may be published.
bool PassGate(bool injecting, const PublishCheck& check, bool passed, PlannerSolution* s);

}  // namespace harrier::planner
