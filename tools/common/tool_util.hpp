#pragma once
// Small helpers shared by the experiment and failover runners (process spawning, files).
#include <atomic>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace harrier::tools {

/// Splits one CSV line (no quoting in Harrier's traces).
std::vector<std::string> SplitCsv(const std::string& line);
/// Writes `text` to `path`; throws std::runtime_error when it cannot.
void WriteFile(const std::string& path, const std::string& text);
/// printf-style formatting of one number.
std::string Fmt(const char* format, double value);
/// Runs argv[0] (a path, or a name looked up on PATH) with stdout and stderr to `log_path`
/// (empty: this process's), waits; the exit code (128 + signal when killed, -1 when the
/// fork failed).
int RunAndWait(const std::vector<std::string>& argv, const std::string& log_path);

/// While alive, a thread at SCHED_FIFO `priority` (io_bridge's) sleeps to 5 ms deadlines
/// and keeps the longest gap between its wake-ups: the machine's own stall, which bounds
/// from below any command gap the stack can show in the same window. harrier_jitter is
/// this probe on its own; harrier_failover runs one beside every flight.
class StallProbe {
 public:
  explicit StallProbe(int priority = 30, double period_ms = 5.0);
  ~StallProbe();
  StallProbe(const StallProbe&) = delete;
  StallProbe& operator=(const StallProbe&) = delete;
  /// Longest gap between wake-ups so far [ms].
  double MaxGapMs() const { return 1e-6 * static_cast<double>(max_gap_ns_.load()); }
  /// False when SCHED_FIFO was refused (the probe then runs at the default scheduler).
  bool realtime() const { return realtime_.load(); }
  struct Stall {
    long long end_ns;  // system clock (as the launcher's trace_epoch_ns) at the late wake-up
    double gap_ms;     // time since the previous wake-up
  };
  /// Every gap longer than two periods so far.
  std::vector<Stall> Stalls() const;
  /// How late each wake-up was against its deadline [ms], in order.
  std::vector<double> LatenessMs() const;

 private:
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::vector<Stall> stalls_;
  std::vector<double> lateness_ms_;
  std::atomic<bool> realtime_{false};
  std::atomic<long long> max_gap_ns_{0};
  std::thread thread_;
};

}  // namespace harrier::tools
