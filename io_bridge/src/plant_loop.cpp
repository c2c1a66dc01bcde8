#include "harrier/io_bridge/plant_loop.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace harrier::io_bridge {

CatchUpStepper::CatchUpStepper(int64_t period_ns, int64_t max_catch_up_steps, int64_t start_ns)
    : period_ns_(period_ns),
      max_catch_up_steps_(max_catch_up_steps),
      start0_ns_(start_ns),
      start_ns_(start_ns) {
  if (period_ns <= 0) throw std::invalid_argument("CatchUpStepper(): period_ns must be > 0");
  if (max_catch_up_steps < 1) {
    throw std::invalid_argument("CatchUpStepper(): max_catch_up_steps must be >= 1");
  }
}

int64_t CatchUpStepper::LatenessNs(int64_t now_ns) const {
  return std::max<int64_t>(0, now_ns - (start_ns_ + tick_ * period_ns_) - period_ns_);
}

CatchUpStepper::Steps CatchUpStepper::Owed(int64_t now_ns) {
  Steps steps;
  const int64_t owed = (now_ns - start_ns_) / period_ns_ - tick_;
  if (owed > max_catch_up_steps_) {
    ++pauses_;
    steps.paused = true;
    steps.stalled_ns = owed * period_ns_;
    start_ns_ += (owed - 1) * period_ns_;
    steps.count = 1;
    return steps;
  }
  steps.count = std::max<int64_t>(owed, 1);
  return steps;
}

std::string CommandGateConfig::Validate() const {
  if (!std::isfinite(command_timeout_s) || command_timeout_s <= 0.0) {
    return "command_timeout_s = " + std::to_string(command_timeout_s) + ": must be > 0";
  }
  if (!safe_command.allFinite()) return "safe_command: must be finite";
  return {};
}

CommandGate::CommandGate(const CommandGateConfig& config)
    : config_(config),
      silence_(static_cast<int64_t>(config.command_timeout_s * 1e9)),
      armed_(!config.hold_until_first_command) {
  const std::string error = config_.Validate();
  if (!error.empty()) throw std::invalid_argument("CommandGate(): config." + error);
}

CommandGate::Output CommandGate::Update(int64_t now_ns, int64_t lateness_ns, int64_t last_rx_ns,
                                        const model::InputVector& received) {
  Output out;
  if (!armed_ && last_rx_ns != 0) {
    armed_ = true;
    out.just_armed = true;
  }
  out.armed = armed_;
  if (!armed_) return out;
  // The chain (measurement -> estimate -> command) needs one round after a stall to catch
  // up, so a stall's length stays credited for one timeout after it.
  silence_.OnWakeUp(now_ns, lateness_ns);
  const bool silent = silence_.Silent(now_ns, last_rx_ns, /*silent_before_first=*/true);
  if (silent != safe_active_) {
    safe_active_ = silent;
    if (silent) ++safe_entries_;
    out.safe_changed = silent;
    out.silence_ns = now_ns - last_rx_ns;
  }
  out.command = safe_active_ ? config_.safe_command : received;
  return out;
}

}  // namespace harrier::io_bridge
