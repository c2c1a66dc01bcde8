#include "clock_probe.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "harrier/services/topics.hpp"

namespace harrier::launch {
namespace {

namespace topics = services::topics;

// At most this many round trips per host (the newest): the estimate follows a drifting
// clock.
constexpr std::size_t kKeptTrips = 50;

}  // namespace

double RoundTrip::OffsetMs() const {
  return 0.5e-6 * static_cast<double>((t2_ns - t1_ns) + (t3_ns - t4_ns));
}

double RoundTrip::RoundTripMs() const {
  return 1e-6 * static_cast<double>((t4_ns - t1_ns) - (t3_ns - t2_ns));
}

OffsetEstimate EstimateOffset(const std::vector<RoundTrip>& trips) {
  OffsetEstimate e;
  const auto best = std::min_element(trips.begin(), trips.end(), [](const auto& a, const auto& b) {
    return a.RoundTripMs() < b.RoundTripMs();
  });
  if (best == trips.end()) return e;
  e.offset_ms = best->OffsetMs();
  e.round_trip_ms = best->RoundTripMs();
  e.samples = static_cast<int>(trips.size());
  return e;
}

std::string ClockOffsetsReport(const std::map<std::string, OffsetEstimate>& offsets,
                               const std::string& reference) {
  std::string out = "clock offsets (host minus " + reference +
                    ", from the shortest round trip; a hop from host A to B is off by "
                    "offset(B) - offset(A)):\n";
  if (offsets.empty()) out += "  no host launcher answered\n";
  char line[160];
  for (const auto& [host, e] : offsets) {
    std::snprintf(line, sizeof(line), "  %-12s %+9.3f ms  (within %.3f ms; %d round trips)\n",
                  host.c_str(), e.offset_ms, 0.5 * e.round_trip_ms, e.samples);
    out += line;
  }
  return out;
}

config::Json ClockOffsetsJson(const std::map<std::string, OffsetEstimate>& offsets) {
  config::Json j = config::Json::object();
  for (const auto& [host, e] : offsets) {
    j[host] = {{"offset_ms", e.offset_ms}, {"round_trip_ms", e.round_trip_ms},
               {"round_trips", e.samples}};
  }
  return j;
}

ClockResponder::ClockResponder(services::Participant& participant, std::string host,
                               int64_t skew_ns)
    : host_(std::move(host)),
      skew_ns_(skew_ns),
      pong_(participant, topics::kClockPong, topics::kClockWriter),
      ping_(participant, topics::kClockPing, topics::kClockReader,
            services::ReaderCallbacks<msg::ClockProbe>{
                [this](const msg::ClockProbe& ping, const services::ReceivedInfo& info) {
                  msg::ClockProbe pong;
                  pong.ping_seq(ping.header().seq());
                  pong.t1_ns(ping.header().stamp_ns());
                  pong.t2_ns(info.receive_ns + skew_ns_);
                  pong.host(host_);
                  pong.asker(ping.header().source());
                  std::lock_guard<std::mutex> lock(mutex_);
                  pong.t3_ns(services::NowNs() + skew_ns_);
                  pong_.Publish(pong);
                },
                nullptr, nullptr}) {}

ClockProber::ClockProber(services::Participant& participant, std::chrono::milliseconds period)
    : participant_(participant),
      period_(period),
      ping_(participant, topics::kClockPing, topics::kClockWriter),
      pong_(participant, topics::kClockPong, topics::kClockReader,
            services::ReaderCallbacks<msg::ClockProbe>{
                [this](const msg::ClockProbe& pong, const services::ReceivedInfo& info) {
                  if (pong.asker() != participant_.name()) return;
                  const RoundTrip trip{pong.t1_ns(), pong.t2_ns(), pong.t3_ns(),
                                       info.receive_ns};
                  std::lock_guard<std::mutex> lock(mutex_);
                  auto& trips = trips_[pong.host().to_string()];
                  trips.push_back(trip);
                  if (trips.size() > kKeptTrips) trips.erase(trips.begin());
                },
                nullptr, nullptr}),
      thread_([this] { Run(); }) {}

ClockProber::~ClockProber() {
  stop_ = true;
  thread_.join();
}

void ClockProber::Run() {
  while (!stop_) {
    msg::ClockProbe ping;
    ping_.Publish(ping);
    std::this_thread::sleep_for(period_);
  }
}

std::map<std::string, OffsetEstimate> ClockProber::Offsets() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<std::string, OffsetEstimate> out;
  for (const auto& [host, trips] : trips_) out[host] = EstimateOffset(trips);
  return out;
}

}  // namespace harrier::launch
