// harrier_replay: republishes an MCAP recording on DDS with its original timing (the
// recorded receive times, i.e. what a subscriber saw), each topic with the QoS recorded in
// its channel metadata and the type name of its schema, as raw CDR (no generated code).
//
//   harrier_replay --bag run.mcap [--rate R | --fast] [--start S] [--loop]
//                  [--topics GLOB]... [--exclude GLOB]... [--wait-readers S]
//                  [--timing-json FILE] [--ignore-crc] [--domain N] [--dds-profiles F]
//
// A damaged file is replayed up to its first error, which is reported with its offset
// (exit 3). A data section CRC mismatch leaves no verified message: nothing is replayed
// unless --ignore-crc (then all of them, exit 3). Timing: message i goes out at
// w0 + (t_i - t_0) / R on the steady clock (absolute sleeps, so errors do not accumulate);
// the send-time error is reported.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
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

constexpr int kExitDamaged = 3;

struct ReplayOptions {
  std::string bag;
  double rate = 1.0;
  bool fast = false;
  double start_s = 0.0;
  bool loop = false;
  std::vector<std::string> topics;
  std::vector<std::string> exclude;
  double wait_readers_s = 5.0;
  std::string timing_json;
  bool ignore_crc = false;
};

int64_t SteadyNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void SleepUntilSteady(int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t_ns % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (services::ShutdownRequested()) return;
  }
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

void CheckOptions(const ReplayOptions& opt) {
  if (!opt.fast && !(opt.rate > 0.0 && opt.rate <= 1000.0)) {
    throw std::invalid_argument("harrier_replay: --rate = " + std::to_string(opt.rate) +
                                ": must be in (0, 1000] (or --fast)");
  }
  if (!(opt.start_s >= 0.0)) {
    throw std::invalid_argument("harrier_replay: --start must be >= 0");
  }
}

using Messages = std::vector<mcap::Message>;

// The valid prefix of the bag, in memory (a 60 s run of the stack is ~10 MB).
struct Bag {
  mcap::Reader reader;   // its schemas and channels
  Messages messages;     // sorted by receive time
  bool damaged = false;  // read up to an error: the exit code is kExitDamaged
};

// Reads opt.bag and logs its damage and warnings. Returns the exit code if nothing is to
// be replayed.
std::optional<int> LoadBag(const ReplayOptions& opt, Bag* bag) {
  mcap::Reader& reader = bag->reader;
  Messages& messages = bag->messages;
  if (!reader.Open(opt.bag)) throw std::runtime_error("harrier_replay: " + reader.error().what);
  mcap::Message m;
  mcap::Reader::Status status;
  while ((status = reader.Next(&m)) == mcap::Reader::Status::kMessage) {
    messages.push_back(std::move(m));
  }
  bag->damaged = status == mcap::Reader::Status::kError;
  if (bag->damaged && reader.data_section_corrupt()) {
    spdlog::error("{} is damaged at offset {}: {}", opt.bag, reader.error().offset,
                  reader.error().what);
  } else if (bag->damaged) {
    spdlog::error("{} is damaged at offset {}: {}; replaying the {} messages before it", opt.bag,
                  reader.error().offset, reader.error().what, messages.size());
  }
  for (const mcap::ReadError& w : reader.warnings()) {
    spdlog::warn("{}: offset {}: {}", opt.bag, w.offset, w.what);
  }
  // Some byte of some message differs from what was recorded, and which one is unknown.
  if (reader.data_section_corrupt()) {
    if (!opt.ignore_crc) {
      spdlog::error(
          "{}: none of its {} messages is replayed (--ignore-crc replays them unverified)", opt.bag,
          messages.size());
      return kExitDamaged;
    }
    spdlog::warn("{}: replaying its {} unverified messages (--ignore-crc)", opt.bag,
                 messages.size());
  }
  std::stable_sort(messages.begin(), messages.end(),
                   [](const mcap::Message& a, const mcap::Message& b) {
                     return a.log_time_ns < b.log_time_ns;
                   });
  if (messages.empty()) {
    spdlog::error("{}: no message to replay", opt.bag);
    return bag->damaged ? kExitDamaged : services::kExitFailure;
  }
  return std::nullopt;
}

// The first message at or after --start.
Messages::const_iterator FirstToReplay(const Messages& messages, double start_s) {
  const uint64_t t_first = messages.front().log_time_ns;
  const uint64_t t_begin = t_first + static_cast<uint64_t>(start_s * 1e9);
  return std::lower_bound(messages.begin(), messages.end(), t_begin,
                          [](const mcap::Message& a, uint64_t t) { return a.log_time_ns < t; });
}

using Writers = std::map<uint16_t, std::unique_ptr<RawWriter>>;

// A writer per selected channel that can be replayed, by channel id.
Writers MakeWriters(services::Participant& participant, const mcap::Reader& reader,
                    const ReplayOptions& opt) {
  Writers writers;
  for (const auto& [id, ch] : reader.channels()) {
    if (!Selected(ch.topic, opt.topics, opt.exclude)) continue;
    const auto schema = reader.schemas().find(ch.schema_id);
    if (schema == reader.schemas().end()) {
      spdlog::warn("channel '{}' has no schema (no DDS type name): not replayed", ch.topic);
      continue;
    }
    if (ch.message_encoding != "cdr") {
      spdlog::warn("channel '{}' has message encoding '{}', not cdr: not replayed", ch.topic,
                   ch.message_encoding);
      continue;
    }
    const TopicInfo info = TopicInfoFromMetadata(ch.topic, schema->second.name, ch.metadata);
    writers[id] = std::make_unique<RawWriter>(participant, info, QosFromMetadata(ch.metadata));
  }
  if (writers.empty()) {
    throw std::invalid_argument("harrier_replay: --topics/--exclude select no channel of " +
                                opt.bag);
  }
  return writers;
}

// Subscribers first: samples sent before a reader matched are lost to it (VOLATILE).
// One deadline for all writers, not --wait-readers each.
void WaitForReaders(const Writers& writers, double wait_readers_s) {
  const auto wait_end = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(wait_readers_s));
  for (const auto& [id, w] : writers) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        wait_end - std::chrono::steady_clock::now());
    if (!w->WaitForMatched(1, std::max(left, std::chrono::milliseconds(0)))) {
      spdlog::warn("no reader on '{}' after {:.1f} s: replaying anyway", w->info().topic,
                   wait_readers_s);
    }
  }
}

struct SendStats {
  uint64_t sent = 0;
  uint64_t refused = 0;
  std::vector<double> send_error_ms;  // of the first pass
};

// Sends [begin, end of messages) on the writers of their channels, on the recorded timing
// scaled by --rate (--fast: without waiting), again with --loop, until shutdown.
SendStats SendTimed(const Messages& messages, Messages::const_iterator begin, Writers& writers,
                    const ReplayOptions& opt) {
  const double rate = opt.fast ? 0.0 : opt.rate;
  SendStats stats;
  stats.send_error_ms.reserve(static_cast<std::size_t>(messages.end() - begin));
  const uint64_t span_ns = messages.back().log_time_ns - begin->log_time_ns;
  const uint64_t loop_gap_ns =
      messages.end() - begin > 1 ? span_ns / static_cast<uint64_t>(messages.end() - begin - 1) : 0;
  int64_t w0 = SteadyNs();
  RawSample sample;
  for (int pass = 0; !services::ShutdownRequested(); ++pass) {
    for (auto it = begin; it != messages.end() && !services::ShutdownRequested(); ++it) {
      const auto w = writers.find(it->channel_id);
      if (w == writers.end()) continue;
      if (!opt.fast) {
        const double offset_ns = static_cast<double>(it->log_time_ns - begin->log_time_ns);
        const int64_t target = w0 + static_cast<int64_t>(offset_ns / rate);
        SleepUntilSteady(target);
        if (pass == 0) {
          stats.send_error_ms.push_back(1e-6 * static_cast<double>(SteadyNs() - target));
        }
      }
      sample.bytes.assign(it->data.begin(), it->data.end());
      if (w->second->Write(sample)) {
        ++stats.sent;
      } else {
        ++stats.refused;
      }
    }
    if (!opt.loop) break;
    w0 +=
        static_cast<int64_t>(static_cast<double>(span_ns + loop_gap_ns) / (opt.fast ? 1e9 : rate));
    if (opt.fast) w0 = SteadyNs();
  }
  return stats;
}

// The summary line on stdout and --timing-json; false (logged) if the JSON cannot be written.
bool Report(const ReplayOptions& opt, const SendStats& stats) {
  const std::vector<double>& send_error_ms = stats.send_error_ms;
  const double p50 = Percentile(send_error_ms, 0.5);
  const double p99 = Percentile(send_error_ms, 0.99);
  const double max =
      send_error_ms.empty() ? 0.0 : *std::max_element(send_error_ms.begin(), send_error_ms.end());
  std::printf("replayed %llu samples (%llu refused); send time error p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
              static_cast<unsigned long long>(stats.sent),
              static_cast<unsigned long long>(stats.refused), p50, p99, max);
  std::fflush(stdout);
  if (opt.timing_json.empty()) return true;
  // The send errors [ms] are null if not finite.
  const config::Json timing = {{"sent", stats.sent},
                                         {"refused", stats.refused},
                                         {"send_error_p50_ms", p50},
                                         {"send_error_p99_ms", p99},
                                         {"send_error_max_ms", max}};
  if (!config::WriteJsonFile(opt.timing_json, timing)) {
    spdlog::error("cannot write the timing to '{}'", opt.timing_json);
    return false;
  }
  return true;
}

int Run(const services::NodeOptions& node, const ReplayOptions& opt) {
  CheckOptions(opt);
  Bag bag;
  if (const std::optional<int> exit_code = LoadBag(opt, &bag)) return *exit_code;
  const Messages& messages = bag.messages;
  const auto begin = FirstToReplay(messages, opt.start_s);
  if (begin == messages.end()) {
    const double length_s =
        1e-9 * static_cast<double>(messages.back().log_time_ns - messages.front().log_time_ns);
    throw std::invalid_argument("harrier_replay: --start = " + std::to_string(opt.start_s) +
                                " s: past the last message (at " + std::to_string(length_s) +
                                " s)");
  }

  services::Participant participant(services::MakeParticipantOptions(node));
  Writers writers = MakeWriters(participant, bag.reader, opt);
  WaitForReaders(writers, opt.wait_readers_s);
  const double rate = opt.fast ? 0.0 : opt.rate;
  spdlog::info("replaying {} of {} messages on {} topics from {:.3f} s at {}{}",
               messages.end() - begin, messages.size(), writers.size(), opt.start_s,
               opt.fast ? std::string("full speed") : std::to_string(rate) + "x",
               opt.loop ? ", looping" : "");

  const SendStats stats = SendTimed(messages, begin, writers, opt);
  for (auto& [id, w] : writers) w->WaitForAcknowledgments(std::chrono::milliseconds(2000));
  const bool json_ok = Report(opt, stats);
  if (bag.damaged) return kExitDamaged;
  return stats.refused == 0 && json_ok ? services::kExitOk : services::kExitFailure;
}

}  // namespace
}  // namespace harrier::record

int main(int argc, char** argv) {
  harrier::record::ReplayOptions opt;
  return harrier::services::RunNode(
      "harrier_replay", argc, argv, /*config_required=*/false,
      [&opt](CLI::App& app) {
        app.add_option("--bag", opt.bag, "MCAP recording")->required();
        app.add_option("--rate", opt.rate, "playback rate (0.5 = half speed, 2 = double)");
        app.add_flag("--fast", opt.fast, "as fast as possible, ignoring the timing");
        app.add_option("--start", opt.start_s, "skip the first S seconds of the recording");
        app.add_flag("--loop", opt.loop, "start again at the end, until SIGINT");
        app.add_option("--topics", opt.topics, "topic glob to replay (repeatable; default all)");
        app.add_option("--exclude", opt.exclude, "topic glob not to replay (repeatable)");
        app.add_option("--wait-readers", opt.wait_readers_s,
                       "wait up to S seconds for a reader on every topic before starting");
        app.add_option("--timing-json", opt.timing_json,
                       "write the send-time errors as JSON (a number that is not finite is "
                       "written as null)");
        app.add_flag("--ignore-crc", opt.ignore_crc,
                     "replay a file whose data section CRC does not match (unverified messages)");
      },
      [&opt](const harrier::services::NodeOptions& node) {
        return harrier::record::Run(node, opt);
      });
}
