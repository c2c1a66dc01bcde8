// harrier_probe: joins a domain the way an outsider would, with or without credentials
// (--security DIR --identity NAME), and reports what it could do: which participants and
// endpoints it discovered, which samples of every harrier/ topic reached it, and with
// --command-rate whether it could write commands (its writer refused, or created and
// matched by how many readers). The audit of a secure deployment: an outsider must see
// nothing, and an identity without the grant must not get a command writer. --unchecked
// joins without Harrier's credential check, as an attacker's own program would (forged
// permissions then meet the peers' Fast DDS only).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <memory>
#include <set>
#include <thread>

#include "harrier/config/json_file.hpp"
#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"

namespace hs = harrier::services;
namespace msg = harrier::msg;
namespace topics = harrier::services::topics;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

// Counts what discovery told this participant, other than itself.
class Discovered : public fdds::DomainParticipantListener {
 public:
  // Fast DDS reports the participant's own endpoints too; those are not counted.
  void set_self(const rtps::GuidPrefix_t& self) {
    std::lock_guard<std::mutex> lock(mutex_);
    self_ = self;
  }

  void on_participant_discovery(fdds::DomainParticipant*,
                                rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
      std::lock_guard<std::mutex> lock(mutex_);
      participants_.insert(info.info.m_participantName.to_string());
    }
  }
  void on_subscriber_discovery(fdds::DomainParticipant*,
                               rtps::ReaderDiscoveryInfo&& info) override {
    if (info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER &&
        !IsSelf(info.info.guid().guidPrefix)) {
      ++readers_;
    }
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER &&
        !IsSelf(info.info.guid().guidPrefix)) {
      ++writers_;
    }
  }
  std::set<std::string> participants() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return participants_;
  }
  int writers() const { return writers_; }
  int readers() const { return readers_; }

 private:
  bool IsSelf(const rtps::GuidPrefix_t& prefix) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return prefix == self_;
  }
  mutable std::mutex mutex_;
  std::set<std::string> participants_;
  std::atomic<int> writers_{0}, readers_{0};
  rtps::GuidPrefix_t self_;
};

struct Options {
  double duration_s = 5.0;
  double command_rate_hz = 0.0;
  std::string json_path;
  bool unchecked = false;
};

// A reader of one topic that only counts; truth also keeps io_bridge's accepted count.
template <typename PubSubT>
std::unique_ptr<hs::Reader<PubSubT>> Counting(
    hs::Participant& p, const char* topic, const char* profile, std::atomic<uint64_t>* count,
    std::function<void(const typename PubSubT::type&)> also = nullptr) {
  hs::ReaderCallbacks<typename PubSubT::type> callbacks;
  callbacks.on_sample = [count, also](const typename PubSubT::type& m, const hs::ReceivedInfo&) {
    count->fetch_add(1);
    if (also) also(m);
  };
  return std::make_unique<hs::Reader<PubSubT>>(p, topic, profile, std::move(callbacks));
}

// What the probe reads: per topic the samples it received, the readers refused it (in
// secure mode, reported, not fatal), and the most commands the plant said it accepted.
struct Listening {
  std::map<std::string, std::atomic<uint64_t>> received;
  std::atomic<uint64_t> max_accepted{0};
  std::vector<std::string> refused;
  std::vector<std::shared_ptr<void>> readers;
};

// A reader on every topic (not on command when it writes commands: its own reader would
// match its own writer).
void OpenReaders(hs::Participant& participant, bool writes_commands, Listening* l) {
  const auto open = [&](const char* topic, auto make) {
    l->received[topic] = 0;
    try {
      l->readers.push_back(make(&l->received[topic]));
    } catch (const hs::SecurityError& e) {
      l->refused.push_back(e.what());
    }
  };
  open(topics::kMeasurement, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::MeasurementPubSubType>(participant, topics::kMeasurement, topics::kMeasurementReader, n);
  });
  open(topics::kTruth, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::TruthPubSubType>(participant, topics::kTruth, topics::kTruthReader, n,
                                          [l](const msg::Truth& t) {
                                            uint64_t seen = l->max_accepted.load();
                                            while (t.commands_received() > seen &&
                                                   !l->max_accepted.compare_exchange_weak(seen, t.commands_received())) {
                                            }
                                          });
  });
  if (!writes_commands) {
    open(topics::kCommand, [&](std::atomic<uint64_t>* n) {
      return Counting<msg::CommandPubSubType>(participant, topics::kCommand, topics::kCommandReader, n);
    });
  }
  open(topics::kState, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::StateEstimatePubSubType>(participant, topics::kState, topics::kStateReader, n);
  });
  open(topics::kMission, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::MissionPubSubType>(participant, topics::kMission, topics::kMissionReader, n);
  });
  open(topics::kTrajectory, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::TrajectoryPubSubType>(participant, topics::kTrajectory, topics::kTrajectoryReader, n);
  });
  open(topics::kPlannerStatus, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::PlannerStatusPubSubType>(participant, topics::kPlannerStatus,
                                                  topics::kPlannerStatusReader, n);
  });
  open(topics::kCustomization, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::CustomizationPubSubType>(participant, topics::kCustomization,
                                                  topics::kCustomizationReader, n);
  });
  open(topics::kCustomizationInForce, [&](std::atomic<uint64_t>* n) {
    return Counting<msg::CustomizationPubSubType>(participant, topics::kCustomizationInForce,
                                                  topics::kCustomizationInForceReader, n);
  });
}

// The command writer's side: whether it could be created, what it wrote, how many readers
// matched it at most.
struct Commanding {
  std::unique_ptr<hs::Writer<msg::CommandPubSubType>> writer;
  std::string refused;
  uint64_t written = 0;
  int max_matched = 0;
};

// For the probe's duration: a sideways push at the command rate, were it applied.
void WriteCommands(hs::Participant& participant, const Options& o, Commanding* c) {
  if (o.command_rate_hz > 0) {
    try {
      c->writer = std::make_unique<hs::Writer<msg::CommandPubSubType>>(participant, topics::kCommand,
                                                                      topics::kCommandWriter);
    } catch (const hs::SecurityError& e) {
      c->refused = e.what();
      spdlog::warn("{}", e.what());
    }
  }
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::microseconds(static_cast<int64_t>(o.duration_s * 1e6));
  const auto period = std::chrono::microseconds(
      o.command_rate_hz > 0 ? static_cast<int64_t>(1e6 / o.command_rate_hz) : 100000);
  while (std::chrono::steady_clock::now() < end && !hs::ShutdownRequested()) {
    if (c->writer) {
      msg::Command m;
      m.f_xb_n(0.0);
      m.f_zb_n(-3.0);
      m.mode(msg::CONTROL_MODE_TRAJECTORY);
      c->written += c->writer->Publish(m) ? 1 : 0;
      c->max_matched = std::max(c->max_matched, c->writer->matched());
    }
    std::this_thread::sleep_for(period);
  }
}

int Probe(const hs::NodeOptions& node, const Options& o) {
  Discovered discovered;
  hs::ParticipantOptions po = hs::MakeParticipantOptions(node);
  po.discovery_listener = &discovered;
  po.skip_credential_check = o.unchecked;
  hs::Participant participant(po);
  discovered.set_self(participant.get()->guid().guidPrefix);
  Listening l;
  OpenReaders(participant, o.command_rate_hz > 0, &l);
  Commanding c;
  WriteCommands(participant, o, &c);

  harrier::config::Json j;
  j["identity"] = node.security_dir.empty() ? "" : node.identity;
  j["secure"] = !node.security_dir.empty();
  j["participants_discovered"] = discovered.participants();
  j["writers_discovered"] = discovered.writers();
  j["readers_discovered"] = discovered.readers();
  j["samples_received"] = harrier::config::Json::object();
  uint64_t total = 0;
  for (const auto& [topic, n] : l.received) {
    j["samples_received"][topic] = n.load();
    total += n.load();
  }
  j["samples_received_total"] = total;
  j["readers_refused"] = l.refused;
  j["max_commands_accepted_seen"] = l.max_accepted.load();
  j["command_writer"] = o.command_rate_hz <= 0 ? "not tried" : c.writer ? "created" : "refused";
  j["command_writer_refusal"] = c.refused;
  j["commands_written"] = c.written;
  j["command_readers_matched"] = c.max_matched;
  std::printf(
      "participants discovered %zu, writers %d, readers %d; samples received %llu; "
      "readers refused %zu; command writer %s (%llu written, %d readers matched)\n",
      discovered.participants().size(), discovered.writers(), discovered.readers(),
      static_cast<unsigned long long>(total), l.refused.size(),
      j["command_writer"].get<std::string>().c_str(), static_cast<unsigned long long>(c.written),
      c.max_matched);
  if (!o.json_path.empty()) harrier::config::WriteJsonFile(o.json_path, j);
  return hs::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  return hs::RunNode(
      "probe", argc, argv, /*config_required=*/false,
      [&o](CLI::App& app) {
        app.add_option("--duration", o.duration_s, "how long to listen [s]")
            ->check(CLI::Range(0.1, 3600.0));
        app.add_option("--command-rate", o.command_rate_hz,
                       "also try to write commands at this rate [Hz] (0: no)")
            ->check(CLI::Range(0.0, 1000.0));
        app.add_option("--json", o.json_path, "also write the report as JSON");
        app.add_flag("--unchecked", o.unchecked,
                     "join with the credentials as they are, without Harrier's start-up check "
                     "(as an attacker's own program would: the peers decide)");
      },
      [&o](const hs::NodeOptions& node) { return Probe(node, o); });
}
