// harrier_latency: attaches to a running stack and prints the per-hop latency
// (measurement -> state -> command) over a window, p50 / p99 / max, and with
// --clock-offsets the offset of each host's clock (a deployment's host launchers answer).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "clock_probe.hpp"
#include "harrier/config/json_file.hpp"
#include "monitor.hpp"

int main(int argc, char** argv) {
  double duration_s = 10.0;
  std::string json_path;
  bool clock_offsets = false;
  return harrier::services::RunNode(
      "latency", argc, argv, /*config_required=*/false,
      [&](CLI::App& app) {
        app.add_option("--duration", duration_s, "measurement window [s]")->check(CLI::Range(0.1, 3600.0));
        app.add_option("--json", json_path,
                       "also write the report as JSON (non-finite numbers as null)");
        app.add_flag("--clock-offsets", clock_offsets,
                     "also estimate each host's clock offset from this one's, by round trips "
                     "to the host launchers of a deployment");
      },
      [&](const harrier::services::NodeOptions& node) {
        namespace hs = harrier::services;
        hs::Participant participant(hs::MakeParticipantOptions(node));
        hs::StackMonitor monitor(participant);
        std::unique_ptr<harrier::launch::ClockProber> clocks;
        if (clock_offsets) clocks = std::make_unique<harrier::launch::ClockProber>(participant);
        spdlog::info("listening on domain {} for {:.1f} s", node.domain_id, duration_s);
        hs::WaitForShutdown(std::chrono::milliseconds(static_cast<int64_t>(duration_s * 1e3)));
        const auto snap = monitor.Get();
        if (snap.commands == 0) {
          spdlog::error("no command seen on domain {}: is the stack running?", node.domain_id);
          return static_cast<int>(hs::kExitFailure);
        }
        std::printf("%s", monitor.LatencyReport().c_str());
        harrier::config::Json json = monitor.LatencyJson();
        if (clocks) {
          const auto offsets = clocks->Offsets();
          std::printf("%s", harrier::launch::ClockOffsetsReport(offsets, "this host").c_str());
          json["clock_offsets"] = harrier::launch::ClockOffsetsJson(offsets);
        }
        if (!json_path.empty()) harrier::config::WriteJsonFile(json_path, json);
        return static_cast<int>(hs::kExitOk);
      });
}
