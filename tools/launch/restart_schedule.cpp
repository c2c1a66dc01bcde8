#include "restart_schedule.hpp"

#include <algorithm>

namespace harrier::launch {

RestartSchedule::Decision RestartSchedule::OnFailure() {
  Decision d;
  if (!policy_.on_failure) {
    given_up_ = true;
    d.why_not = "restart policy never";
    return d;
  }
  if (static_cast<uint32_t>(restarts_) >= policy_.max_restarts) {
    given_up_ = true;
    d.why_not = std::to_string(restarts_) + " restarts used";
    return d;
  }
  d.delay_s = std::min(next_backoff_s_, policy_.max_backoff_s);
  next_backoff_s_ = std::min(2.0 * next_backoff_s_, policy_.max_backoff_s);
  return d;
}

}  // namespace harrier::launch
