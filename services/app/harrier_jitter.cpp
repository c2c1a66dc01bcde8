// harrier_jitter: is this machine fit for the 200 Hz loop? A thread at SCHED_FIFO sleeps to
// absolute 5 ms deadlines (as io_bridge's loop does) and reports how late it wakes up:
// p50, p99, max, and the wake-ups later than two periods, which no process on the machine
// can beat (a command gap at io_bridge is at least as long). No DDS, nothing else running.
//   harrier_jitter [--duration 15] [--period-ms 5] [--realtime-priority 50] [--json FILE]
#include <sched.h>
#include <time.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "harrier/services/latency.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Harrier: wake-up lateness of a periodic SCHED_FIFO thread on this machine"};
  double duration_s = 15.0;
  double period_ms = 5.0;
  int priority = 50;
  std::string json_path;
  app.add_option("--duration", duration_s, "measurement window [s]")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--period-ms", period_ms, "sleep period [ms]")->check(CLI::Range(0.1, 1000.0));
  app.add_option("--realtime-priority", priority, "SCHED_FIFO priority 1-99 (0: default scheduler)")
      ->check(CLI::Range(0, 99));
  app.add_option("--json", json_path, "also write the report as JSON");
  CLI11_PARSE(app, argc, argv);

  if (priority > 0) {
    sched_param param{};
    param.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
      std::fprintf(stderr, "SCHED_FIFO priority %d refused (%s): default scheduler\n", priority,
                   std::strerror(errno));
      priority = 0;
    }
  }
  const auto period_ns = static_cast<long long>(period_ms * 1e6);
  const auto to_ns = [](const timespec& t) { return t.tv_sec * 1000000000LL + t.tv_nsec; };
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  const long long start_ns = to_ns(now);
  long long due_ns = start_ns;
  harrier::services::SampleStats late_ms;
  std::vector<std::pair<double, double>> long_gaps;  // (time [s], gap [ms]) beyond 2 periods
  long long prev_ns = start_ns;
  while (to_ns(now) - start_ns < static_cast<long long>(duration_s * 1e9)) {
    due_ns += period_ns;
    const timespec due{static_cast<time_t>(due_ns / 1000000000LL), static_cast<long>(due_ns % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, nullptr) == EINTR) {
    }
    clock_gettime(CLOCK_MONOTONIC, &now);
    const long long t_ns = to_ns(now);
    late_ms.Add(1e-6 * static_cast<double>(t_ns - due_ns));
    if (t_ns - prev_ns > 2 * period_ns) {
      long_gaps.emplace_back(1e-9 * static_cast<double>(t_ns - start_ns), 1e-6 * static_cast<double>(t_ns - prev_ns));
    }
    prev_ns = t_ns;
    if (t_ns > due_ns + period_ns) due_ns = t_ns;  // a stall: resume the grid from now
  }
  std::printf("%zu wake-ups every %.1f ms over %.1f s at %s: late p50 %.3f ms, p99 %.3f ms, "
              "max %.3f ms; %zu gaps longer than 2 periods\n",
              late_ms.count(), period_ms, duration_s,
              priority > 0 ? ("SCHED_FIFO " + std::to_string(priority)).c_str() : "the default scheduler",
              late_ms.Percentile(50), late_ms.Percentile(99), late_ms.Max(), long_gaps.size());
  for (const auto& [t, gap] : long_gaps) std::printf("  gap at %7.2f s: %.1f ms\n", t, gap);
  if (!json_path.empty()) {
    std::ofstream json(json_path);
    json << "{\"period_ms\": " << period_ms << ", \"duration_s\": " << duration_s
         << ", \"priority\": " << priority << ", \"wakeups\": " << late_ms.count()
         << ", \"late_p50_ms\": " << late_ms.Percentile(50) << ", \"late_p99_ms\": "
         << late_ms.Percentile(99) << ", \"late_max_ms\": " << late_ms.Max()
         << ", \"gaps_over_2_periods\": " << long_gaps.size() << "}\n";
    if (!json) {
      std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return 0;
}
