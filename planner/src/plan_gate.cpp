#include "harrier/planner/plan_gate.hpp"

namespace harrier::planner {

bool PassGate(bool injecting, const PublishCheck& check, bool passed, PlannerSolution* s) {
  if (injecting) {
    s->status = ntg::NtgStatus::kNumericalFailure;
    s->message = "injected failure";
    return false;
  }
  std::string error;
  if (s->ok() && !passed && check && !check(*s, &error)) {
    s->status = ntg::NtgStatus::kNumericalFailure;
    s->message = "publish check: " + error;
  }
  return s->ok();
}

}  // namespace harrier::planner
