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
  if (hold) {
    const std::string error = hold->Validate();
    if (!error.empty()) return "hold." + error;
    // The ladder: the hold's estimate outlives a command timeout (hover_hold.hpp).
    if (!(hold->measurement_timeout_s > command_timeout_s)) {
      return "hold.measurement_timeout_s = " + std::to_string(hold->measurement_timeout_s) +
             ": must be > command_timeout_s (" + std::to_string(command_timeout_s) + ")";
    }
  }
  return {};
}

const char* ToString(CommandVerdict verdict) {
  switch (verdict) {
    case CommandVerdict::kAccept:
      return "accepted";
    case CommandVerdict::kRelease:
      return "release";
    case CommandVerdict::kNonFinite:
      return "non-finite";
    case CommandVerdict::kStale:
      return "stale";
    case CommandVerdict::kUnstamped:
      return "unstamped";
    case CommandVerdict::kFuture:
      return "future-stamped";
    case CommandVerdict::kReleaseIgnored:
      return "ignored release";
  }
  return "unknown";
}

CommandVerdict ClassifyCommand(const model::InputVector& u, bool release,
                               int64_t measurement_stamp_ns, int64_t now_ns, int64_t max_age_ns,
                               const CommandInForce& in_force) {
  if (measurement_stamp_ns <= 0) return CommandVerdict::kUnstamped;
  if (measurement_stamp_ns > now_ns + kMaxStampLeadNs) return CommandVerdict::kFuture;
  if (release) {
    // A release says "no estimate since the one behind my last command": it is late by
    // design (state_timeout), so it is not judged stale, only against that command.
    const bool supersedes = in_force.any && in_force.same_writer &&
                            measurement_stamp_ns >= in_force.measurement_stamp_ns;
    return supersedes ? CommandVerdict::kRelease : CommandVerdict::kReleaseIgnored;
  }
  if (!u.allFinite()) return CommandVerdict::kNonFinite;
  if (now_ns - measurement_stamp_ns > max_age_ns) return CommandVerdict::kStale;
  return CommandVerdict::kAccept;
}

const char* ToString(Rung rung) {
  switch (rung) {
    case Rung::kHeld:
      return "held";
    case Rung::kCommand:
      return "command";
    case Rung::kHold:
      return "hover hold";
    case Rung::kSafe:
      return "safe command";
  }
  return "unknown";
}

CommandGate::CommandGate(const CommandGateConfig& config)
    : config_(config),
      silence_(static_cast<int64_t>(config.command_timeout_s * 1e9)),
      armed_(!config.hold_until_first_command) {
  const std::string error = config_.Validate();
  if (!error.empty()) throw std::invalid_argument("CommandGate(): config." + error);
  if (config_.hold) hold_.emplace(*config_.hold);
}

void CommandGate::OnMeasurement(double plant_t_s, const model::PositionVector& y) {
  if (hold_) hold_->OnMeasurement(plant_t_s, y);
}

CommandGate::Output CommandGate::Update(int64_t now_ns, int64_t lateness_ns, double plant_t_s,
                                        const Received& received) {
  Output out;
  if (!armed_ && received.last_rx_ns != 0) {
    armed_ = true;
    out.just_armed = true;
  }
  out.armed = armed_;
  if (!armed_) return out;
  // The chain (measurement -> estimate -> command) needs one round after a stall to catch
  // up, so a stall's length stays credited for one timeout after it.
  silence_.OnWakeUp(now_ns, lateness_ns);
  const bool silent = received.released ||
                      silence_.Silent(now_ns, received.last_rx_ns, /*silent_before_first=*/true);
  Rung next = Rung::kCommand;
  if (silent) {
    next = Rung::kSafe;
    if (hold_ && (rung_ == Rung::kHold || hold_->Engage(plant_t_s))) next = Rung::kHold;
  }
  std::optional<model::InputVector> held;
  if (next == Rung::kHold) {
    held = hold_->Command(plant_t_s);
    if (!held) next = Rung::kSafe;  // the estimate became unusable while holding
  }
  if (next != rung_) {
    out.changed_from = rung_;
    out.silence_ns = received.last_rx_ns == 0 ? 0 : now_ns - received.last_rx_ns;
    hold_entries_ += next == Rung::kHold ? 1 : 0;
    safe_entries_ += next == Rung::kSafe ? 1 : 0;
    rung_ = next;
  }
  out.rung = rung_;
  out.command = rung_ == Rung::kCommand ? received.u : held ? *held : config_.safe_command;
  if (hold_) hold_->SetInput(out.command);
  return out;
}

}  // namespace harrier::io_bridge
