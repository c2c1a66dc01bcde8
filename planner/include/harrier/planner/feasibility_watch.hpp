#pragma once
// Whether the customization version in force still admits a plan: after it is applied, a
// run of failed solves with none converged says the change left no feasible plan (or none
// the solver finds in its budget), which the planner reports on its status (the tracker's
// fallback applies once the plans stop). A converged solve clears it.
#include <cstdint>
#include <string>

namespace harrier::planner {

class FeasibilityWatch {
 public:
  /// failures_in_a_row: failed solves after a change, none converged, that make it unflyable.
  explicit FeasibilityWatch(int failures_in_a_row = 5) : limit_(failures_in_a_row) {}

  /// Version `version` was applied.
  void Applied(uint32_t version) {
    version_ = version;
    failures_ = 0;
    converged_since_ = false;
    unflyable_ = false;
  }
  /// A solve ended; `why` is the failure's message. True when that changed unflyable().
  bool Solved(bool converged, const std::string& why) {
    const bool before = unflyable_;
    if (converged) {
      converged_since_ = true;
      failures_ = 0;
      unflyable_ = false;
      reason_.clear();
    } else if (version_ != 0 && !converged_since_ && ++failures_ >= limit_) {
      unflyable_ = true;
      reason_ = why;
    }
    return unflyable_ != before;
  }

  bool unflyable() const { return unflyable_; }
  uint32_t version() const { return unflyable_ ? version_ : 0; }
  const std::string& reason() const { return reason_; }

 private:
  int limit_;
  uint32_t version_ = 0;
  int failures_ = 0;
  bool converged_since_ = false;
  bool unflyable_ = false;
  std::string reason_;
};

}  // namespace harrier::planner
