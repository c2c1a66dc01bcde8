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
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "harrier/config/json_file.hpp"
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

void CheckOptions(const RecordOptions& opt) {
  if (opt.flush_ms < 1 || opt.flush_ms > 10000) {
    throw std::invalid_argument("harrier_record: --flush-ms = " + std::to_string(opt.flush_ms) +
                                ": must be in [1, 10000]");
  }
}

std::vector<const TopicInfo*> SelectTopics(const RecordOptions& opt) {
  std::vector<const TopicInfo*> selected;
  for (const TopicInfo& t : HarrierTopics()) {
    if (Selected(t.topic, opt.include, opt.exclude)) selected.push_back(&t);
  }
  if (selected.empty()) {
    throw std::invalid_argument("harrier_record: the --include/--exclude patterns select no topic");
  }
  return selected;
}

// Per topic: received (taken from DDS), written, dropped (lost in the middleware, rejected
// for resource limits, or failed to write).
struct TopicCounts {
  std::string topic;
  uint64_t received = 0;
  uint64_t written = 0;
  uint64_t dropped = 0;
};

// The DDS readers and the file they write to. Members are destroyed in reverse order:
// the readers, whose callbacks use the file, the mutex and the channel states, go first.
class Recorder {
 public:
  Recorder(const services::NodeOptions& node, const RecordOptions& opt,
           std::vector<const TopicInfo*> topics)
      : opt_(opt),
        topics_(std::move(topics)),
        participant_(services::MakeParticipantOptions(node)),
        channels_(topics_.size()) {
    file_.Open(opt_.output);
  }
  Recorder(const Recorder&) = delete;  // the reader callbacks hold `this`
  Recorder& operator=(const Recorder&) = delete;

  std::size_t topic_count() const { return topics_.size(); }

  // A schema per type and a channel per topic, flushed before the first sample arrives.
  void AddChannels() {
    std::map<std::string, uint16_t> schema_ids;
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      const TopicInfo& info = *topics_[i];
      auto& schema_id = schema_ids[info.type_name];
      if (schema_id == 0) {
        schema_id = static_cast<uint16_t>(schema_ids.size());
        file_.AddSchema({schema_id, info.type_name, "omgidl", IdlText(info.family)});
      }
      const fdds::DataWriterQos writer_qos = participant_.WriterQos(info.writer_profile);
      mcap::Channel ch;
      ch.id = static_cast<uint16_t>(i + 1);
      ch.schema_id = schema_id;
      ch.topic = info.topic;
      ch.message_encoding = "cdr";
      ch.metadata = QosToMetadata(writer_qos, info);
      if (!file_.AddChannel(ch)) {
        throw std::runtime_error("harrier_record: cannot write to " + opt_.output);
      }
      channels_[i].channel_id = ch.id;
    }
    file_.Flush();
  }

  // From here on samples are appended to the file on the listener threads.
  void StartReaders() {
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      const TopicInfo& info = *topics_[i];
      const fdds::DataWriterQos writer_qos = participant_.WriterQos(info.writer_profile);
      fdds::DataReaderQos qos = participant_.ReaderQos("recorder_reader");
      // Request no more than the writers offer, and the same ownership kind, or no match.
      qos.reliability().kind = writer_qos.reliability().kind;
      qos.durability().kind = writer_qos.durability().kind == fdds::VOLATILE_DURABILITY_QOS
                                  ? fdds::VOLATILE_DURABILITY_QOS
                                  : fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      qos.ownership().kind = writer_qos.ownership().kind;
      readers_.push_back(std::make_unique<RawReader>(
          participant_, info, qos,
          [this, state = &channels_[i]](const RawSample& s, int64_t receive_ns, int64_t source_ns) {
            std::lock_guard<std::mutex> lock(mutex_);
            if (file_.WriteMessage(
                    state->channel_id, state->next_sequence, static_cast<uint64_t>(receive_ns),
                    static_cast<uint64_t>(source_ns), s.bytes.data(), s.bytes.size())) {
              ++state->written;
              ++state->next_sequence;
            } else {
              ++state->write_failures;
            }
          }));
    }
  }

  // Hands the file buffer to the OS every --flush-ms until shutdown or --duration.
  void FlushUntilStopped(std::chrono::steady_clock::time_point wall_start) {
    bool write_error_logged = false;
    while (!services::WaitForShutdown(std::chrono::milliseconds(opt_.flush_ms))) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!file_.Flush() && !write_error_logged) {
          spdlog::error("writing {} failed (disk full?); samples are counted as dropped",
                        opt_.output);
          write_error_logged = true;
        }
      }
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
      if (opt_.duration_s > 0 && elapsed >= opt_.duration_s) break;
    }
  }

  // Deletes the readers, so the counters are final.
  std::vector<TopicCounts> StopReaders() {
    std::vector<uint64_t> lost(topics_.size());
    for (std::size_t i = 0; i < readers_.size(); ++i) {
      lost[i] = readers_[i]->lost() + readers_[i]->rejected();
    }
    readers_.clear();  // no callback runs past this point
    std::vector<TopicCounts> counts(topics_.size());
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      const ChannelState& c = channels_[i];
      counts[i] = {topics_[i]->topic, c.written + c.write_failures, c.written,
                   c.write_failures + lost[i]};
    }
    return counts;
  }

  bool Close() { return file_.Close(); }
  uint64_t bytes_written() const { return file_.bytes_written(); }

 private:
  const RecordOptions& opt_;
  const std::vector<const TopicInfo*> topics_;
  services::Participant participant_;
  mcap::Writer file_;
  std::mutex mutex_;  // guards file_ and channels_
  std::vector<ChannelState> channels_;
  std::vector<std::unique_ptr<RawReader>> readers_;
};

struct Usage {
  double cpu_s = 0.0;
  double wall_s = 0.0;
  double cpu_pct = 0.0;
  uint64_t bytes = 0;
  bool closed = false;
};

// The table and the CPU use on stdout; returns the totals.
TopicCounts PrintReport(const std::vector<TopicCounts>& counts, const Usage& usage) {
  TopicCounts total;
  std::printf("%-26s %10s %10s %10s\n", "topic", "received", "written", "dropped");
  for (const TopicCounts& c : counts) {
    total.received += c.received;
    total.written += c.written;
    total.dropped += c.dropped;
    std::printf("%-26s %10llu %10llu %10llu\n", c.topic.c_str(),
                static_cast<unsigned long long>(c.received),
                static_cast<unsigned long long>(c.written),
                static_cast<unsigned long long>(c.dropped));
  }
  std::printf("%-26s %10llu %10llu %10llu\n", "total",
              static_cast<unsigned long long>(total.received),
              static_cast<unsigned long long>(total.written),
              static_cast<unsigned long long>(total.dropped));
  std::printf("recorder CPU %.2f s over %.2f s wall = %.2f %% of one core; %llu bytes%s\n",
              usage.cpu_s, usage.wall_s, usage.cpu_pct,
              static_cast<unsigned long long>(usage.bytes), usage.closed ? "" : " (CLOSE FAILED)");
  std::fflush(stdout);
  return total;
}

// --stats-json; false (logged) if the file cannot be written.
bool WriteStatsJson(const RecordOptions& opt, const std::vector<TopicCounts>& counts,
                    const TopicCounts& total, const Usage& usage) {
  config::Json topics = config::Json::array();
  for (const TopicCounts& c : counts) {
    topics.push_back({{"topic", c.topic},
                      {"received", c.received},
                      {"written", c.written},
                      {"dropped", c.dropped}});
  }
  // cpu_s, wall_s, cpu_percent: null if not finite.
  const config::Json stats = {{"output", opt.output},
                                        {"topics", std::move(topics)},
                                        {"received", total.received},
                                        {"written", total.written},
                                        {"dropped", total.dropped},
                                        {"cpu_s", usage.cpu_s},
                                        {"wall_s", usage.wall_s},
                                        {"cpu_percent", usage.cpu_pct},
                                        {"closed", usage.closed}};
  if (!config::WriteJsonFile(opt.stats_json, stats)) {
    spdlog::error("cannot write the statistics to '{}'", opt.stats_json);
    return false;
  }
  return true;
}

int Run(const services::NodeOptions& node, const RecordOptions& opt) {
  CheckOptions(opt);
  Recorder recorder(node, opt, SelectTopics(opt));
  recorder.AddChannels();
  recorder.StartReaders();
  spdlog::info("recording {} topics to {} (flush every {} ms)", recorder.topic_count(), opt.output,
               opt.flush_ms);

  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  recorder.FlushUntilStopped(wall_start);
  const std::vector<TopicCounts> counts = recorder.StopReaders();
  Usage usage;
  usage.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  usage.cpu_s = CpuSeconds() - cpu_start;
  usage.closed = recorder.Close();
  usage.bytes = recorder.bytes_written();
  usage.cpu_pct = usage.wall_s > 0 ? 100.0 * usage.cpu_s / usage.wall_s : 0.0;

  const TopicCounts total = PrintReport(counts, usage);
  const bool stats_ok = opt.stats_json.empty() || WriteStatsJson(opt, counts, total, usage);
  spdlog::info("stopping: {} samples received, {} written, {} dropped; CPU {:.2f} %",
               total.received, total.written, total.dropped, usage.cpu_pct);
  return usage.closed && stats_ok ? services::kExitOk : services::kExitFailure;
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
