// harrier_jitter: is this machine fit for the 200 Hz loop? A thread at SCHED_FIFO sleeps to
// absolute 5 ms deadlines (as io_bridge's loop does; tools::StallProbe, which
// harrier_failover runs beside every flight) and reports how late it wakes up: p50, p99,
// max, and the wake-ups later than two periods, which no process on the machine can beat
// (a command gap at io_bridge is at least as long). No DDS, nothing else running.
//   harrier_jitter [--duration 15] [--period-ms 5] [--realtime-priority 50] [--json FILE]
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "harrier/services/latency.hpp"
#include "harrier/services/runtime.hpp"
#include "harrier/config/json_file.hpp"
#include "tool_util.hpp"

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
  app.add_option("--json", json_path, "also write the report as JSON (non-finite numbers as null)");
  CLI11_PARSE(app, argc, argv);

  const long long start_ns = harrier::services::NowNs();  // the probe's stall stamps' clock
  harrier::services::SampleStats late_ms;
  std::vector<harrier::tools::StallProbe::Stall> stalls;
  bool realtime = false;
  {
    const harrier::tools::StallProbe probe(priority, period_ms);
    std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
    for (const double late : probe.LatenessMs()) late_ms.Add(late);
    stalls = probe.Stalls();
    realtime = probe.realtime();
  }
  if (priority > 0 && !realtime) {
    std::fprintf(stderr, "SCHED_FIFO priority %d refused: measured at the default scheduler\n",
                 priority);
  }
  std::printf("%zu wake-ups every %.1f ms over %.1f s at %s: late p50 %.3f ms, p99 %.3f ms, "
              "max %.3f ms; %zu gaps longer than 2 periods\n",
              late_ms.count(), period_ms, duration_s,
              realtime ? ("SCHED_FIFO " + std::to_string(priority)).c_str() : "the default scheduler",
              late_ms.Percentile(50), late_ms.Percentile(99), late_ms.Max(), stalls.size());
  for (const auto& st : stalls) {
    std::printf("  gap at %7.2f s: %.1f ms\n", 1e-9 * static_cast<double>(st.end_ns - start_ns),
                st.gap_ms);
  }
  if (!json_path.empty()) {
    const harrier::config::Json json = {{"period_ms", period_ms},
                                       {"duration_s", duration_s},
                                       {"priority", realtime ? priority : 0},
                                       {"wakeups", late_ms.count()},
                                       {"late_p50_ms", late_ms.Percentile(50)},
                                       {"late_p99_ms", late_ms.Percentile(99)},
                                       {"late_max_ms", late_ms.Max()},
                                       {"gaps_over_2_periods", stalls.size()}};
    if (!harrier::config::WriteJsonFile(json_path, json)) {
      std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return 0;
}
