#include "harrier/tracker/arming_gate.hpp"

#include <cmath>
#include <stdexcept>

namespace harrier::tracker {

std::string ArmingGateConfig::Validate() const {
  if (min_ready_planners < 0) {
    return "min_ready_planners = " + std::to_string(min_ready_planners) + ": must be >= 0";
  }
  if (!std::isfinite(status_timeout_s) || !(status_timeout_s > 0.0)) {
    return "status_timeout_s = " + std::to_string(status_timeout_s) + ": must be > 0";
  }
  return {};
}

ArmingGate::ArmingGate(const ArmingGateConfig& config)
    : config_(config), status_timeout_ns_(static_cast<int64_t>(config.status_timeout_s * 1e9)) {
  const std::string error = config_.Validate();
  if (!error.empty()) throw std::invalid_argument("ArmingGate(): config." + error);
  armed_ = config_.min_ready_planners == 0;
}

void ArmingGate::OnPlannerStatus(const std::string& planner_id, bool ready, int64_t now_ns) {
  planners_[planner_id] = Heard{ready, now_ns};
}

std::vector<std::string> ArmingGate::Ready(int64_t now_ns) const {
  std::vector<std::string> ready;
  for (const auto& [name, heard] : planners_) {
    if (heard.ready && now_ns - heard.at_ns <= status_timeout_ns_) ready.push_back(name);
  }
  return ready;
}

bool ArmingGate::Armed(int64_t now_ns) {
  if (!armed_ && trajectory_ &&
      static_cast<int>(Ready(now_ns).size()) >= config_.min_ready_planners) {
    armed_ = true;
  }
  return armed_;
}

std::string ArmingGate::WaitingFor(int64_t now_ns) const {
  if (armed_) return {};
  const std::vector<std::string> ready = Ready(now_ns);
  std::string why = std::to_string(ready.size()) + " of " +
                    std::to_string(config_.min_ready_planners) + " planners ready";
  if (!ready.empty()) {
    why += " (";
    for (std::size_t i = 0; i < ready.size(); ++i) why += (i > 0 ? ", " : "") + ready[i];
    why += ")";
  }
  for (const auto& [name, heard] : planners_) {
    if (!(heard.ready && now_ns - heard.at_ns <= status_timeout_ns_)) {
      why += "; " + name + (now_ns - heard.at_ns > status_timeout_ns_ ? " silent" : " warming up");
    }
  }
  if (!trajectory_) why += "; no trajectory yet";
  return why;
}

}  // namespace harrier::tracker
