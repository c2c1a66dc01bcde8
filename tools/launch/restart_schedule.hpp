#pragma once
// When a supervised process that ended unexpectedly is started again (deployment.proto,
// RestartPolicy): with ON_FAILURE after backoff_s, the delay doubling at each restart up to
// max_backoff_s, at most max_restarts times in all; with NEVER not at all. Pure arithmetic:
// the host supervisor owns the clock and the process.
#include <cstdint>
#include <optional>
#include <string>

namespace harrier::launch {

struct RestartPolicySpec {
  bool on_failure = false;
  double backoff_s = 1.0;
  double max_backoff_s = 30.0;
  uint32_t max_restarts = 5;
};

class RestartSchedule {
 public:
  explicit RestartSchedule(const RestartPolicySpec& policy = {})
      : policy_(policy), next_backoff_s_(policy.backoff_s) {}

  struct Decision {
    std::optional<double> delay_s;  // restart after this long; none: given up
    std::string why_not;            // when given up
  };
  /// The process ended unexpectedly.
  Decision OnFailure();
  /// It was started again.
  void OnRestarted() { ++restarts_; }

  int restarts() const { return restarts_; }
  bool given_up() const { return given_up_; }
  uint32_t max_restarts() const { return policy_.max_restarts; }

 private:
  RestartPolicySpec policy_;
  double next_backoff_s_;
  int restarts_ = 0;
  bool given_up_ = false;
};

}  // namespace harrier::launch
