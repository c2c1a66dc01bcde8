#pragma once
// The policies of io_bridge's real-time plant loop, apart from DDS and the clock:
//
//   CatchUpStepper  keeps plant time locked to the wall clock. Tick k is due at
//                   start + k period; a late wake-up is made up with extra integration
//                   steps under the current command, as the real fan keeps flying. Only a
//                   stall longer than max_catch_up_steps (the process was stopped or
//                   starved) pauses the plant: the schedule moves on by the stall.
//   CommandGate     what the plant is commanded. Until the first command it holds the
//                   initial state (when hold_until_first_command); after it, the newest
//                   command, or the safe command while commands are missing for longer
//                   than command_timeout (a stall of io_bridge's own loop credited,
//                   model::SilenceTimeout).
//
// Times are nanoseconds; neither class is thread safe, and neither throws after
// construction.
#include <cstdint>
#include <optional>
#include <string>

#include "harrier/model/silence_timeout.hpp"
#include "harrier/model/types.hpp"

namespace harrier::io_bridge {

class CatchUpStepper {
 public:
  /// Throws std::invalid_argument("CatchUpStepper(): ...") unless period_ns > 0 and
  /// max_catch_up_steps >= 1.
  CatchUpStepper(int64_t period_ns, int64_t max_catch_up_steps, int64_t start_ns);

  /// How late a wake-up at now_ns is, beyond one period past the next tick's due time.
  int64_t LatenessNs(int64_t now_ns) const;

  struct Steps {
    int64_t count = 1;        // integration steps to take now (at least one)
    bool paused = false;      // the stall was too long: the plant paused for it
    int64_t stalled_ns = 0;   // when paused: how long the plant paused
  };
  /// The steps owed at now_ns. A pause moves the schedule on, so that the next steps are
  /// due from now.
  Steps Owed(int64_t now_ns);
  /// One integration step was taken.
  void Stepped() { ++tick_; }

  int64_t tick() const { return tick_; }
  /// When the next tick is due.
  int64_t NextWakeNs() const { return start_ns_ + (tick_ + 1) * period_ns_; }
  /// How far the schedule moved on for pauses: plant time t is wall time t + this.
  int64_t ScheduleShiftNs() const { return start_ns_ - start0_ns_; }
  uint64_t pauses() const { return pauses_; }

 private:
  int64_t period_ns_;
  int64_t max_catch_up_steps_;
  int64_t start0_ns_;
  int64_t start_ns_;
  int64_t tick_ = 0;
  uint64_t pauses_ = 0;
};

struct CommandGateConfig {
  double command_timeout_s = 0.05;
  model::InputVector safe_command = model::InputVector::Zero();  // [N]
  bool hold_until_first_command = true;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

class CommandGate {
 public:
  /// Throws std::invalid_argument("CommandGate(): config.field = value: rule").
  explicit CommandGate(const CommandGateConfig& config);

  struct Output {
    bool armed = false;        // the plant is live (integrate it)
    bool just_armed = false;   // the first command arrived on this update
    model::InputVector command = model::InputVector::Zero();  // to apply, when armed
    std::optional<bool> safe_changed;  // true: entered the safe command, false: left it
    int64_t silence_ns = 0;    // since the newest command, when safe_changed
  };
  /// One loop iteration at now_ns (system clock, as last_rx_ns), lateness_ns late, with the
  /// newest accepted command `received` that arrived at last_rx_ns (0: none yet).
  Output Update(int64_t now_ns, int64_t lateness_ns, int64_t last_rx_ns,
                const model::InputVector& received);

  bool armed() const { return armed_; }
  bool safe_active() const { return safe_active_; }
  uint64_t safe_entries() const { return safe_entries_; }

 private:
  CommandGateConfig config_;
  model::SilenceTimeout silence_;
  bool armed_;
  bool safe_active_ = false;
  uint64_t safe_entries_ = 0;
};

}  // namespace harrier::io_bridge
