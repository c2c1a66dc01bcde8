// harrier_bag: inspects MCAP recordings (no DDS).
//   harrier_bag info FILE           duration, start/end, topics with type, count, rate (as
//                                   `ros2 bag info`), and the file's state
//   harrier_bag seq FILE [--json F] per topic and source: samples, first/last header.seq,
//                                   gaps (decodes the CDR with the generated types)
//   harrier_bag timing A B [--rate R] [--json F]
//                                   inter-sample timing of B (a re-recording of a replay of
//                                   A) against A: |dt_B - dt_A / R| p50/p99/max per topic
// Exit codes: 0 file(s) complete, 1 cannot read / check failed, 2 bad command line,
// 3 damaged or unclosed file (the valid prefix was still listed and used; after a data
// section CRC mismatch everything listed is unverified).
// JSON (--json): numbers that are not finite (NaN, inf) are written as null.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include <CLI/CLI.hpp>
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/config/json_file.hpp"
#include "harrier/record/mcap.hpp"

namespace harrier::record {
namespace {

constexpr int kExitDamaged = 3;

using config::Json;

// Strings from a file (topics, decoded sources) may hold invalid UTF-8: WriteJsonFile
// replaces it.
void WriteJson(const std::string& path, const Json& json) {
  if (!config::WriteJsonFile(path, json)) {
    throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
  }
}

std::string FormatTime(uint64_t ns) {
  const std::time_t s = static_cast<std::time_t>(ns / 1000000000ULL);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%b %e %Y %H:%M:%S", &tm);
  char out[128];
  std::snprintf(out, sizeof(out), "%s.%09llu UTC (%llu.%09llu)", buf,
                static_cast<unsigned long long>(ns % 1000000000ULL),
                static_cast<unsigned long long>(ns / 1000000000ULL),
                static_cast<unsigned long long>(ns % 1000000000ULL));
  return out;
}

void PrintState(const mcap::FileSummary& s, uint64_t valid_bytes) {
  for (const mcap::ReadError& w : s.warnings) {
    std::printf("warning:           offset %llu: %s\n", static_cast<unsigned long long>(w.offset),
                w.what.c_str());
  }
  if (s.complete && !s.error) {
    std::printf("State:             complete (footer read)\n");
    return;
  }
  std::printf("State:             DAMAGED at offset %llu: %s\n",
              static_cast<unsigned long long>(s.error_detail.offset), s.error_detail.what.c_str());
  if (s.data_section_corrupt) {
    std::printf(
        "                   valid prefix: none verified (the %llu messages listed above passed "
        "only the structural checks)\n",
        static_cast<unsigned long long>(s.messages));
  } else {
    std::printf("                   valid prefix: %llu of %llu bytes, listed above\n",
                static_cast<unsigned long long>(valid_bytes),
                static_cast<unsigned long long>(s.file_size));
  }
}

int Info(const std::string& path) {
  mcap::Reader reader;
  if (!reader.Open(path)) {
    std::fprintf(stderr, "harrier_bag info: %s\n", reader.error().what.c_str());
    return 1;
  }
  const mcap::FileSummary s = mcap::Summarize(reader);
  const double duration_s = s.messages > 0 ? 1e-9 * static_cast<double>(s.end_ns - s.start_ns) : 0;
  std::printf("Files:             %s\n", path.c_str());
  std::printf("Bag size:          %.1f KiB (%llu bytes)\n", static_cast<double>(s.file_size) / 1024.0,
              static_cast<unsigned long long>(s.file_size));
  std::printf("Storage id:        mcap (profile \"%s\")\n", reader.profile().c_str());
  std::printf("Duration:          %.3f s\n", duration_s);
  if (s.messages > 0) {
    std::printf("Start:             %s\n", FormatTime(s.start_ns).c_str());
    std::printf("End:               %s\n", FormatTime(s.end_ns).c_str());
  }
  std::printf("Messages:          %llu\n", static_cast<unsigned long long>(s.messages));
  std::printf("Topic information:\n");
  for (const auto& [id, ch] : s.channels) {
    const auto count_it = s.counts.find(id);
    const uint64_t n = count_it == s.counts.end() ? 0 : count_it->second;
    double rate = 0.0;
    if (n > 1) {
      const double span =
          1e-9 * static_cast<double>(s.last_log_ns.at(id) - s.first_log_ns.at(id));
      if (span > 0) rate = static_cast<double>(n - 1) / span;
    }
    const auto schema_it = s.schemas.find(ch.schema_id);
    const std::string type = schema_it == s.schemas.end() ? "(no schema)" : schema_it->second.name;
    const auto qos = [&ch](const char* k) {
      const auto it = ch.metadata.find(k);
      return it == ch.metadata.end() ? std::string("?") : it->second;
    };
    std::printf("  Topic: %-24s | Type: %-28s | Count: %7llu | Rate: %7.2f Hz | "
                "Serialization: %s | QoS: %s %s %s depth %s deadline %s ns %s\n",
                ch.topic.c_str(), type.c_str(), static_cast<unsigned long long>(n), rate,
                ch.message_encoding.c_str(), qos("reliability").c_str(), qos("durability").c_str(),
                qos("history").c_str(), qos("history_depth").c_str(), qos("deadline_ns").c_str(),
                qos("ownership").c_str());
  }
  PrintState(s, reader.valid_bytes());
  return s.complete && !s.error ? 0 : kExitDamaged;
}

struct Header {
  std::string source;
  uint64_t seq = 0;
};

// Decodes a sample's SampleHeader with the generated type of `type_name`.
using HeaderDecoder = std::function<bool(const std::string& bytes, Header* out)>;

template <typename PubSubT>
HeaderDecoder MakeDecoder() {
  return [](const std::string& bytes, Header* out) {
    PubSubT type;
    typename PubSubT::type msg;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
    std::copy(bytes.begin(), bytes.end(), payload.data);
    payload.length = static_cast<uint32_t>(bytes.size());
    if (!type.deserialize(&payload, &msg)) return false;
    out->source = msg.header().source();
    out->seq = msg.header().seq();
    return true;
  };
}

const std::map<std::string, HeaderDecoder>& Decoders() {
  static const std::map<std::string, HeaderDecoder> d = {
      {"harrier::msg::Measurement", MakeDecoder<msg::MeasurementPubSubType>()},
      {"harrier::msg::Truth", MakeDecoder<msg::TruthPubSubType>()},
      {"harrier::msg::Command", MakeDecoder<msg::CommandPubSubType>()},
      {"harrier::msg::StateEstimate", MakeDecoder<msg::StateEstimatePubSubType>()},
      {"harrier::msg::Mission", MakeDecoder<msg::MissionPubSubType>()},
      {"harrier::msg::Trajectory", MakeDecoder<msg::TrajectoryPubSubType>()},
      {"harrier::msg::PlannerStatus", MakeDecoder<msg::PlannerStatusPubSubType>()},
  };
  return d;
}

struct SeqStats {
  uint64_t samples = 0;
  uint64_t first = 0;
  uint64_t last = 0;
  uint64_t missing = 0;     // seqs skipped between first and last
  uint64_t duplicates = 0;  // seq not above the previous one
  uint64_t undecodable = 0;
};

int Seq(const std::string& path, const std::string& json_path) {
  mcap::Reader reader;
  if (!reader.Open(path)) {
    std::fprintf(stderr, "harrier_bag seq: %s\n", reader.error().what.c_str());
    return 1;
  }
  std::map<std::pair<std::string, std::string>, SeqStats> stats;  // (topic, source)
  mcap::Message m;
  mcap::Reader::Status status;
  while ((status = reader.Next(&m)) == mcap::Reader::Status::kMessage) {
    const mcap::Channel& ch = reader.channels().at(m.channel_id);
    const auto schema = reader.schemas().find(ch.schema_id);
    const auto dec = schema == reader.schemas().end() ? Decoders().end()
                                                       : Decoders().find(schema->second.name);
    Header h;
    if (dec == Decoders().end() || !dec->second(m.data, &h)) {
      ++stats[{ch.topic, "?"}].undecodable;
      continue;
    }
    SeqStats& s = stats[{ch.topic, h.source}];
    if (s.samples == 0) {
      s.first = h.seq;
    } else if (h.seq <= s.last) {
      ++s.duplicates;
    } else {
      s.missing += h.seq - s.last - 1;
    }
    s.last = std::max(s.last, h.seq);
    ++s.samples;
  }
  std::printf("%-24s %-12s %9s %9s %9s %8s %8s %8s\n", "topic", "source", "samples", "first_seq",
              "last_seq", "missing", "dup", "bad");
  Json streams = Json::array();
  for (const auto& [key, s] : stats) {
    std::printf("%-24s %-12s %9llu %9llu %9llu %8llu %8llu %8llu\n", key.first.c_str(),
                key.second.c_str(), static_cast<unsigned long long>(s.samples),
                static_cast<unsigned long long>(s.first), static_cast<unsigned long long>(s.last),
                static_cast<unsigned long long>(s.missing),
                static_cast<unsigned long long>(s.duplicates),
                static_cast<unsigned long long>(s.undecodable));
    streams.push_back({{"topic", key.first},
                       {"source", key.second},
                       {"samples", s.samples},
                       {"first_seq", s.first},
                       {"last_seq", s.last},
                       {"missing", s.missing},
                       {"duplicates", s.duplicates},
                       {"undecodable", s.undecodable}});
  }
  if (!json_path.empty()) {
    WriteJson(json_path,
              {{"file", path}, {"complete", reader.complete()}, {"streams", std::move(streams)}});
  }
  if (status == mcap::Reader::Status::kError) {
    std::printf("DAMAGED at offset %llu: %s (counts above are of the %s)\n",
                static_cast<unsigned long long>(reader.error().offset), reader.error().what.c_str(),
                reader.data_section_corrupt() ? "unverified messages" : "valid prefix");
    return kExitDamaged;
  }
  return 0;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())));
  return v[i];
}

// log times of each payload, per topic, in file order
std::map<std::string, std::vector<std::pair<std::string, uint64_t>>> ReadTimeline(
    const std::string& path, bool* damaged) {
  mcap::Reader reader;
  std::map<std::string, std::vector<std::pair<std::string, uint64_t>>> out;
  if (!reader.Open(path)) throw std::runtime_error(reader.error().what);
  mcap::Message m;
  mcap::Reader::Status status;
  while ((status = reader.Next(&m)) == mcap::Reader::Status::kMessage) {
    out[reader.channels().at(m.channel_id).topic].emplace_back(std::move(m.data), m.log_time_ns);
  }
  if (status == mcap::Reader::Status::kError) {
    std::printf("%s DAMAGED at offset %llu: %s (using the %s)\n", path.c_str(),
                static_cast<unsigned long long>(reader.error().offset), reader.error().what.c_str(),
                reader.data_section_corrupt() ? "unverified messages" : "valid prefix");
    *damaged = true;
  }
  return out;
}

int Timing(const std::string& original, const std::string& replayed, double rate,
           const std::string& json_path) {
  if (!(rate > 0)) throw std::invalid_argument("harrier_bag timing: --rate must be > 0");
  bool damaged = false;
  const auto a = ReadTimeline(original, &damaged);
  const auto b = ReadTimeline(replayed, &damaged);
  std::vector<double> all;
  std::printf("%-24s %8s %8s %10s %10s %10s\n", "topic", "pairs", "missing", "p50 [ms]", "p99 [ms]",
              "max [ms]");
  Json topics = Json::array();
  for (const auto& [topic, samples_b] : b) {
    const auto it = a.find(topic);
    if (it == a.end()) continue;
    std::unordered_map<std::string, uint64_t> time_a;
    for (const auto& [data, t] : it->second) time_a.emplace(data, t);
    std::vector<double> err;
    bool have_prev = false;
    uint64_t prev_a = 0;
    uint64_t prev_b = 0;
    for (const auto& [data, tb] : samples_b) {
      const auto ta = time_a.find(data);
      if (ta == time_a.end()) {
        have_prev = false;
        continue;
      }
      if (have_prev && ta->second >= prev_a) {
        const double da = 1e-6 * static_cast<double>(ta->second - prev_a) / rate;
        const double db = 1e-6 * (static_cast<double>(tb) - static_cast<double>(prev_b));
        err.push_back(std::abs(db - da));
      }
      have_prev = true;
      prev_a = ta->second;
      prev_b = tb;
    }
    const uint64_t missing = it->second.size() > samples_b.size() ? it->second.size() - samples_b.size() : 0;
    std::printf("%-24s %8zu %8llu %10.3f %10.3f %10.3f\n", topic.c_str(), err.size(),
                static_cast<unsigned long long>(missing), Percentile(err, 0.5),
                Percentile(err, 0.99), err.empty() ? 0.0 : *std::max_element(err.begin(), err.end()));
    topics.push_back({{"topic", topic},
                      {"pairs", err.size()},
                      {"missing", missing},
                      {"p50_ms", Percentile(err, 0.5)},
                      {"p99_ms", Percentile(err, 0.99)}});
    all.insert(all.end(), err.begin(), err.end());
  }
  const double p50 = Percentile(all, 0.5);
  const double p99 = Percentile(all, 0.99);
  const double max = all.empty() ? 0.0 : *std::max_element(all.begin(), all.end());
  std::printf("%-24s %8zu %8s %10.3f %10.3f %10.3f\n", "all", all.size(), "", p50, p99, max);
  if (!json_path.empty()) {
    WriteJson(json_path, {{"rate", rate},
                          {"topics", std::move(topics)},
                          {"pairs", all.size()},
                          {"p50_ms", p50},
                          {"p99_ms", p99},
                          {"max_ms", max}});
  }
  if (all.empty()) {
    std::printf("no sample of %s found in %s\n", original.c_str(), replayed.c_str());
    return 1;
  }
  return damaged ? kExitDamaged : 0;
}

}  // namespace
}  // namespace harrier::record

int main(int argc, char** argv) {
  CLI::App app{"harrier_bag: inspect Harrier MCAP recordings"};
  app.require_subcommand(1);
  std::string file;
  std::string other;
  std::string json;
  double rate = 1.0;
  auto* info = app.add_subcommand("info", "duration, start/end, topics with type, count and rate");
  info->add_option("file", file, "MCAP file")->required();
  auto* seq = app.add_subcommand("seq", "per topic and source: header.seq continuity (loss check)");
  seq->add_option("file", file, "MCAP file")->required();
  seq->add_option("--json", json, "write the result as JSON");
  auto* timing = app.add_subcommand("timing", "inter-sample timing of a replay's re-recording");
  timing->add_option("original", file, "the recording that was replayed")->required();
  timing->add_option("replayed", other, "a recording of the replay")->required();
  timing->add_option("--rate", rate, "the replay rate");
  timing->add_option("--json", json,
                     "write the result as JSON (numbers that are not finite are null)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (*info) return harrier::record::Info(file);
    if (*seq) return harrier::record::Seq(file, json);
    return harrier::record::Timing(file, other, rate, json);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "harrier_bag: %s\n", e.what());
    return 1;
  }
}
