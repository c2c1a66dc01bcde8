// harrier_record: records DDS topics of a running stack as raw CDR into an MCAP file,
// without compiling in their types (RawPubSubType). One channel per topic, QoS of the
// topic's writer profile in the channel metadata, the IDL text as the schema. Samples are
// appended on the listener thread (a memcpy into the file buffer, under one mutex) and the
// buffer is handed to the OS every --flush-ms, so a killed recorder leaves a readable
// prefix; a clean stop (SIGINT/SIGTERM, --duration) writes the summary and footer.
//
//   harrier_record --output run.mcap [--include GLOB]... [--exclude GLOB]... [--duration S]
//                  [--flush-ms 100] [--stats-json FILE] [--domain N] [--dds-profiles F]
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "harrier/record/catalog.hpp"
#include "harrier/record/mcap.hpp"
#include "harrier/record/raw_endpoints.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/runtime.hpp"

namespace harrier::record {
namespace {

struct RecordOptions {
  std::string output;
  std::vector<std::string> include;
  std::vector<std::string> exclude;
  double duration_s = 0.0;
  int flush_ms = 100;
  std::string stats_json;
};

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct ChannelState {
  uint16_t channel_id = 0;
  uint32_t next_sequence = 1;
  uint64_t written = 0;
  uint64_t write_failures = 0;
};

int Run(const services::NodeOptions& node, const RecordOptions& opt) {
  if (opt.flush_ms < 1 || opt.flush_ms > 10000) {
    throw std::invalid_argument("harrier_record: --flush-ms = " + std::to_string(opt.flush_ms) +
                                ": must be in [1, 10000]");
  }
  std::vector<const TopicInfo*> selected;
  for (const TopicInfo& t : HarrierTopics()) {
    if (Selected(t.topic, opt.include, opt.exclude)) selected.push_back(&t);
  }
  if (selected.empty()) {
    throw std::invalid_argument("harrier_record: the --include/--exclude patterns select no topic");
  }

  services::Participant participant(services::MakeParticipantOptions(node));
  mcap::Writer file;
  file.Open(opt.output);
  std::mutex mutex;  // guards file and channels
  std::vector<ChannelState> channels(selected.size());
  std::map<std::string, uint16_t> schema_ids;

  std::vector<std::unique_ptr<RawReader>> readers;
  for (std::size_t i = 0; i < selected.size(); ++i) {
    const TopicInfo& info = *selected[i];
    auto& schema_id = schema_ids[info.type_name];
    if (schema_id == 0) {
      schema_id = static_cast<uint16_t>(schema_ids.size());
      file.AddSchema({schema_id, info.type_name, "omgidl", IdlText(info.family)});
    }
    const fdds::DataWriterQos writer_qos = participant.WriterQos(info.writer_profile);
    mcap::Channel ch;
    ch.id = static_cast<uint16_t>(i + 1);
    ch.schema_id = schema_id;
    ch.topic = info.topic;
    ch.message_encoding = "cdr";
    ch.metadata = QosToMetadata(writer_qos, info);
    if (!file.AddChannel(ch)) throw std::runtime_error("harrier_record: cannot write to " + opt.output);
    channels[i].channel_id = ch.id;
  }
  file.Flush();

  for (std::size_t i = 0; i < selected.size(); ++i) {
    const TopicInfo& info = *selected[i];
    const fdds::DataWriterQos writer_qos = participant.WriterQos(info.writer_profile);
    fdds::DataReaderQos qos = participant.ReaderQos("recorder_reader");
    // Request no more than the writers offer, and the same ownership kind, or no match.
    qos.reliability().kind = writer_qos.reliability().kind;
    qos.durability().kind = writer_qos.durability().kind == fdds::VOLATILE_DURABILITY_QOS
                                ? fdds::VOLATILE_DURABILITY_QOS
                                : fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    qos.ownership().kind = writer_qos.ownership().kind;
    ChannelState* state = &channels[i];
    readers.push_back(std::make_unique<RawReader>(
        participant, info, qos,
        [&file, &mutex, state](const RawSample& s, int64_t receive_ns, int64_t source_ns) {
          std::lock_guard<std::mutex> lock(mutex);
          if (file.WriteMessage(state->channel_id, state->next_sequence,
                                static_cast<uint64_t>(receive_ns),
                                static_cast<uint64_t>(source_ns), s.bytes.data(),
                                s.bytes.size())) {
            ++state->written;
            ++state->next_sequence;
          } else {
            ++state->write_failures;
          }
        }));
  }
  spdlog::info("recording {} topics to {} (flush every {} ms)", selected.size(), opt.output,
               opt.flush_ms);

  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  bool write_error_logged = false;
  while (!services::WaitForShutdown(std::chrono::milliseconds(opt.flush_ms))) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!file.Flush() && !write_error_logged) {
        spdlog::error("writing {} failed (disk full?); samples are counted as dropped", opt.output);
        write_error_logged = true;
      }
    }
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (opt.duration_s > 0 && elapsed >= opt.duration_s) break;
  }
  std::vector<uint64_t> lost(selected.size());
  std::vector<uint64_t> taken(selected.size());
  for (std::size_t i = 0; i < readers.size(); ++i) {
    lost[i] = readers[i]->lost() + readers[i]->rejected();
  }
  readers.clear();  // no callback runs past this point
  for (std::size_t i = 0; i < selected.size(); ++i) {
    taken[i] = channels[i].written + channels[i].write_failures;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double cpu_s = CpuSeconds() - cpu_start;
  const bool closed = file.Close();

  // Report: per topic received (taken from DDS), written, dropped (lost in the middleware,
  // rejected for resource limits, or failed to write).
  uint64_t total_received = 0;
  uint64_t total_written = 0;
  uint64_t total_dropped = 0;
  nlohmann::ordered_json topics = nlohmann::ordered_json::array();
  std::printf("%-26s %10s %10s %10s\n", "topic", "received", "written", "dropped");
  for (std::size_t i = 0; i < selected.size(); ++i) {
    const ChannelState& c = channels[i];
    const uint64_t received = taken[i];
    const uint64_t dropped = c.write_failures + lost[i];
    total_received += received;
    total_written += c.written;
    total_dropped += dropped;
    std::printf("%-26s %10llu %10llu %10llu\n", selected[i]->topic.c_str(),
                static_cast<unsigned long long>(received), static_cast<unsigned long long>(c.written),
                static_cast<unsigned long long>(dropped));
    topics.push_back({{"topic", selected[i]->topic},
                      {"received", received},
                      {"written", c.written},
                      {"dropped", dropped}});
  }
  const double cpu_pct = wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0;
  std::printf("%-26s %10llu %10llu %10llu\n", "total",
              static_cast<unsigned long long>(total_received),
              static_cast<unsigned long long>(total_written),
              static_cast<unsigned long long>(total_dropped));
  std::printf("recorder CPU %.2f s over %.2f s wall = %.2f %% of one core; %llu bytes%s\n", cpu_s,
              wall_s, cpu_pct, static_cast<unsigned long long>(file.bytes_written()),
              closed ? "" : " (CLOSE FAILED)");
  std::fflush(stdout);
  bool stats_ok = true;
  if (!opt.stats_json.empty()) {
    // cpu_s, wall_s, cpu_percent: null if not finite (nlohmann writes NaN and inf so).
    const nlohmann::ordered_json stats = {{"output", opt.output},
                                          {"topics", std::move(topics)},
                                          {"received", total_received},
                                          {"written", total_written},
                                          {"dropped", total_dropped},
                                          {"cpu_s", cpu_s},
                                          {"wall_s", wall_s},
                                          {"cpu_percent", cpu_pct},
                                          {"closed", closed}};
    std::ofstream out(opt.stats_json);
    // Indented, so `grep '"key": value'` finds a field; a path that is not UTF-8 is
    // replaced, not fatal.
    out << stats.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << "\n";
    if (!out) {
      spdlog::error("cannot write the statistics to '{}'", opt.stats_json);
      stats_ok = false;
    }
  }
  spdlog::info("stopping: {} samples received, {} written, {} dropped; CPU {:.2f} %", total_received,
               total_written, total_dropped, cpu_pct);
  return closed && stats_ok ? services::kExitOk : services::kExitFailure;
}

}  // namespace
}  // namespace harrier::record

int main(int argc, char** argv) {
  harrier::record::RecordOptions opt;
  return harrier::services::RunNode(
      "harrier_record", argc, argv, /*config_required=*/false,
      [&opt](CLI::App& app) {
        app.add_option("--output,-o", opt.output, "MCAP file to write")->required();
        app.add_option("--include", opt.include,
                       "topic glob to record (repeatable; default: every topic)");
        app.add_option("--exclude", opt.exclude, "topic glob not to record (repeatable)");
        app.add_option("--duration", opt.duration_s, "stop after S seconds (0: until SIGINT)");
        app.add_option("--flush-ms", opt.flush_ms, "hand the file buffer to the OS this often");
        app.add_option("--stats-json", opt.stats_json,
                       "write the counters and CPU use as JSON (a number that is not finite "
                       "is written as null)");
      },
      [&opt](const harrier::services::NodeOptions& node) {
        return harrier::record::Run(node, opt);
      });
}
