// harrier_latency: attaches to a running stack and prints the per-hop latency
// (measurement -> state -> command) over a window, p50 / p99 / max.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>

#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "monitor.hpp"

int main(int argc, char** argv) {
  double duration_s = 10.0;
  std::string json_path;
  return harrier::services::RunNode(
      "latency", argc, argv, /*config_required=*/false,
      [&](CLI::App& app) {
        app.add_option("--duration", duration_s, "measurement window [s]")->check(CLI::Range(0.1, 3600.0));
        app.add_option("--json", json_path,
                       "also write the report as JSON (non-finite numbers as null)");
      },
      [&](const harrier::services::NodeOptions& node) {
        namespace hs = harrier::services;
        hs::Participant participant(hs::MakeParticipantOptions(node));
        hs::StackMonitor monitor(participant);
        spdlog::info("listening on domain {} for {:.1f} s", node.domain_id, duration_s);
        hs::WaitForShutdown(std::chrono::milliseconds(static_cast<int64_t>(duration_s * 1e3)));
        const auto snap = monitor.Get();
        if (snap.commands == 0) {
          spdlog::error("no command seen on domain {}: is the stack running?", node.domain_id);
          return static_cast<int>(hs::kExitFailure);
        }
        std::printf("%s", monitor.LatencyReport().c_str());
        if (!json_path.empty()) harrier::config::WriteJsonFile(json_path, monitor.LatencyJson());
        return static_cast<int>(hs::kExitOk);
      });
}
