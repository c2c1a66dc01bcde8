#pragma once
// The policies of io_bridge's real-time plant loop, apart from DDS and the clock:
//
//   CatchUpStepper  keeps plant time locked to the wall clock. Tick k is due at
//                   start + k period; a late wake-up is made up with extra integration
//                   steps under the current command, as the real fan keeps flying. Only a
//                   stall longer than max_catch_up_steps (the process was stopped or
//                   starved) pauses the plant: the schedule moves on by the stall.
//   CommandGate     what the plant is commanded, a ladder of three rungs. Until the first
//                   command it holds the initial state (when hold_until_first_command);
//                   after it:
//                     COMMAND  the newest command, while one arrived within command_timeout
//                              (a stall of io_bridge's own loop credited,
//                              model::SilenceTimeout) and the tracker has not released
//                              control (a WATCHDOG command: its estimates stopped);
//                     HOLD     else the hover hold on io_bridge's own measurements
//                              (hover_hold.hpp), engaged where the vehicle is;
//                     SAFE     else, when the hold's estimate is unusable (no measurement
//                              fused within its measurement_timeout) or no hold is
//                              configured: the open-loop safe command.
//                   Commands that return hand control back at once.
//   ClassifyCommand which received commands count. Every command carries the stamp of the
//                   measurement it was computed from, and io_bridge stamped that
//                   measurement itself, so the stamp is checked on io_bridge's own time
//                   axis: one without a stamp or stamped after the present is refused
//                   (it was not computed from this plant's measurements), and so is one
//                   computed from a measurement older than the command timeout (a writer's
//                   history delivered late after a cut link), or a non-finite one. A
//                   release counts only from the writer of the command in force and only
//                   when it is no older than that command: a release held back in a
//                   history, or another writer's, cannot take the plant from the tracker.
//
// Times are nanoseconds on monotonic clocks (the system clock may step): the gate's on
// one (io_bridge: steady_clock), the stamps' on the plant's sample axis, which io_bridge
// derives from steady_clock too. Neither class is thread safe, and neither throws after
// construction.
#include <cstdint>
#include <optional>
#include <string>

#include "harrier/io_bridge/hover_hold.hpp"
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
  double command_timeout_s = 0.12;
  model::InputVector safe_command = model::InputVector::Zero();  // [N]
  bool hold_until_first_command = true;
  // The HOLD rung; absent: commands stopping go straight to the safe command.
  std::optional<HoverHoldConfig> hold;

  /// Empty when valid, else "field = value: rule".
  std::string Validate() const;
};

/// What a received command is.
enum class CommandVerdict {
  kAccept,          // a command to apply
  kRelease,         // the tracker released control (mode WATCHDOG): the plant holds itself
  kNonFinite,       // refused
  kStale,           // refused: computed from a measurement older than max_age_ns
  kUnstamped,       // refused: no measurement stamp (not computed from this plant's)
  kFuture,          // refused: stamped after the present on the plant's axis
  kReleaseIgnored,  // a release from another writer than the command in force, or older
};
const char* ToString(CommandVerdict verdict);

/// The command in force, as a release is judged against it.
struct CommandInForce {
  bool any = false;                 // a command was accepted
  int64_t measurement_stamp_ns = 0;  // its stamp
  bool same_writer = false;         // the sample being classified comes from its writer
};

/// A stamp may lead the present by this much (the two clock readings that put io_bridge's
/// axis together), no more.
constexpr int64_t kMaxStampLeadNs = 2'000'000;

/// measurement_stamp_ns: the stamp of the measurement the command was computed from, on
/// the plant's sample axis; now_ns: the present on that axis.
CommandVerdict ClassifyCommand(const model::InputVector& u, bool release,
                               int64_t measurement_stamp_ns, int64_t now_ns, int64_t max_age_ns,
                               const CommandInForce& in_force);

/// The rungs of the ladder (and the plant held before its first command).
enum class Rung { kHeld, kCommand, kHold, kSafe };
const char* ToString(Rung rung);

class CommandGate {
 public:
  /// Throws std::invalid_argument("CommandGate(): config.field = value: rule"), or what
  /// HoverHold's constructor throws.
  explicit CommandGate(const CommandGateConfig& config);

  /// The newest accepted command, as the process's inbox holds it.
  struct Received {
    int64_t last_rx_ns = 0;  // when it arrived (the gate's monotonic clock); 0: none yet
    model::InputVector u = model::InputVector::Zero();
    bool released = false;   // the newest command was a release (kRelease)
  };

  struct Output {
    bool armed = false;        // the plant is live (integrate it)
    bool just_armed = false;   // the first command arrived on this update
    model::InputVector command = model::InputVector::Zero();  // to apply, when armed
    Rung rung = Rung::kHeld;
    std::optional<Rung> changed_from;  // the rung changed on this update, from this one
    int64_t silence_ns = 0;    // since the newest command, when changed_from
  };
  /// One loop iteration at now_ns (monotonic, as last_rx_ns), lateness_ns late, at plant
  /// time plant_t_s [s] (the measurements' time axis).
  Output Update(int64_t now_ns, int64_t lateness_ns, double plant_t_s, const Received& received);

  /// A measurement the plant interface took at plant_t_s: the hold's estimator fuses it.
  void OnMeasurement(double plant_t_s, const model::PositionVector& y);

  bool armed() const { return armed_; }
  Rung rung() const { return rung_; }
  bool safe_active() const { return rung_ == Rung::kSafe; }
  uint64_t hold_entries() const { return hold_entries_; }
  uint64_t safe_entries() const { return safe_entries_; }
  /// The hover hold (null when none is configured).
  const HoverHold* hold() const { return hold_ ? &*hold_ : nullptr; }

 private:
  CommandGateConfig config_;
  model::SilenceTimeout silence_;
  std::optional<HoverHold> hold_;
  bool armed_;
  Rung rung_ = Rung::kHeld;
  uint64_t hold_entries_ = 0;
  uint64_t safe_entries_ = 0;
};

}  // namespace harrier::io_bridge
