#pragma once
// Clock offsets between hosts from round trips over DDS (clock.idl). Every hop latency
// between hosts is a difference of two hosts' clocks, so it is only as good as their
// synchronisation; the console and harrier_latency report each host's offset beside the
// latencies. Like NTP, the estimate is the offset of the shortest round trip seen: its
// error is at most half that round trip.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "harrier/config/json_file.hpp"
#include "harrier/msg/clockPubSubTypes.h"
#include "harrier/services/dds.hpp"

namespace harrier::launch {

/// One round trip: t1 ping sent (asker's clock), t2 received and t3 answered (the host's),
/// t4 answer received (asker's) [ns].
struct RoundTrip {
  int64_t t1_ns = 0, t2_ns = 0, t3_ns = 0, t4_ns = 0;
  /// The host's clock minus the asker's [ms].
  double OffsetMs() const;
  /// Time on the wire and in the stacks, both ways [ms].
  double RoundTripMs() const;
};

struct OffsetEstimate {
  double offset_ms = 0.0;      // host minus asker, from the shortest round trip
  double round_trip_ms = 0.0;  // that round trip: the estimate is within half of it
  int samples = 0;
};

/// The estimate from `trips` (none: samples == 0).
OffsetEstimate EstimateOffset(const std::vector<RoundTrip>& trips);

/// One line per host, offsets from `reference` (the asking host), and what they do to
/// the hop figures.
std::string ClockOffsetsReport(const std::map<std::string, OffsetEstimate>& offsets,
                               const std::string& reference);
/// {host: {offset_ms, round_trip_ms, round_trips}}.
config::Json ClockOffsetsJson(const std::map<std::string, OffsetEstimate>& offsets);

/// Answers pings as host `host` (a host launcher runs one). `skew_ns` is added to its
/// stamps: fault injection, to check what the report makes of a wrong clock.
class ClockResponder {
 public:
  ClockResponder(services::Participant& participant, std::string host, int64_t skew_ns = 0);

 private:
  std::string host_;
  int64_t skew_ns_;
  std::mutex mutex_;
  services::Writer<msg::ClockProbePubSubType> pong_;
  services::Reader<msg::ClockProbePubSubType> ping_;
};

/// Pings every `period` and keeps the round trips of each answering host.
class ClockProber {
 public:
  explicit ClockProber(services::Participant& participant,
                       std::chrono::milliseconds period = std::chrono::milliseconds(200));
  ~ClockProber();
  std::map<std::string, OffsetEstimate> Offsets() const;

 private:
  void Run();

  services::Participant& participant_;
  std::chrono::milliseconds period_;
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<RoundTrip>> trips_;
  services::Writer<msg::ClockProbePubSubType> ping_;
  services::Reader<msg::ClockProbePubSubType> pong_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace harrier::launch
