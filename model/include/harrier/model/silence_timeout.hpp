#pragma once
// Has a periodic input stream gone silent? The control loops' watchdog rule.
//
// A loop that wakes up late (its process or the whole machine stalled) sees its inputs
// arrive late by as much, through no fault of their sender. So the loop reports each
// wake-up, and the length of its last late wake-up is added to the timeout for one
// timeout after that wake-up: the sender's chain (measurement -> estimate -> command) needs
// a round to catch up. Only the sender's own silence trips it.
#include <algorithm>
#include <cstdint>

namespace harrier::model {

class SilenceTimeout {
 public:
  /// timeout_ns: the longest silence tolerated without a stall of this loop.
  explicit SilenceTimeout(int64_t timeout_ns) : timeout_ns_(timeout_ns) {}

  /// A wake-up of the loop at now_ns that came lateness_ns later than due (0: on time).
  void OnWakeUp(int64_t now_ns, int64_t lateness_ns) {
    if (lateness_ns > 0) {
      stall_ns_ = lateness_ns;
      stall_end_ns_ = now_ns;
    }
  }

  /// The tolerance in force at now_ns: the timeout plus the credited stall.
  int64_t Tolerance(int64_t now_ns) const {
    const int64_t credit = now_ns - stall_end_ns_ <= timeout_ns_ ? stall_ns_ : 0;
    return timeout_ns_ + credit;
  }

  /// True when the last input (received at last_rx_ns; 0: none yet) is older than the
  /// tolerance. With no input yet, `silent_before_first` decides.
  bool Silent(int64_t now_ns, int64_t last_rx_ns, bool silent_before_first) const {
    if (last_rx_ns == 0) return silent_before_first;
    return now_ns - last_rx_ns > Tolerance(now_ns);
  }

 private:
  int64_t timeout_ns_;
  int64_t stall_ns_ = 0;      // length of the last late wake-up
  int64_t stall_end_ns_ = 0;  // when it ended
};

}  // namespace harrier::model
