#pragma once
// spdlog set-up and a throttle for logs inside loops above 1 Hz (spdlog has none).
#include <cstdint>
#include <string>

#include <spdlog/spdlog.h>

namespace harrier::services {

/// Sets the default logger's pattern (with the process name) and level
/// ("trace", "debug", "info", "warn", "error"). Throws std::invalid_argument on a bad level.
void InitLogging(const std::string& process_name, const std::string& level);

/// Lets one message through per period; counts the ones it held back.
class LogThrottle {
 public:
  explicit LogThrottle(double period_s) : period_ns_(static_cast<int64_t>(period_s * 1e9)) {}
  /// True when a message may be logged at `now_ns`; `suppressed` then holds how many
  /// were held back since the last one.
  bool Allow(int64_t now_ns, uint64_t* suppressed = nullptr) {
    if (now_ns - last_ns_ < period_ns_) {
      ++suppressed_;
      return false;
    }
    if (suppressed != nullptr) *suppressed = suppressed_;
    suppressed_ = 0;
    last_ns_ = now_ns;
    return true;
  }

 private:
  int64_t period_ns_;
  int64_t last_ns_ = INT64_MIN / 2;
  uint64_t suppressed_ = 0;
};

}  // namespace harrier::services
