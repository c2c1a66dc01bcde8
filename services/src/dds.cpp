#include "harrier/services/dds.hpp"

#include <algorithm>
#include <atomic>
#include <memory>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <spdlog/spdlog.h>

#include "harrier/services/rtps_guard.hpp"

namespace harrier::services {
namespace {
using eprosima::fastrtps::types::ReturnCode_t;

// XML files are loaded once per process; loading the same file twice re-registers its
// profiles and Fast DDS logs an error for each.
std::mutex g_profiles_mutex;
std::string g_profiles_loaded;
std::atomic<bool> g_leave_without_notice{false};
}  // namespace

void LeaveDomainsWithoutNotice() { g_leave_without_notice = true; }

namespace {
namespace frtps = eprosima::fastdds::rtps;

// The guard of rtps_guard.hpp around a participant's transport (Fast DDS's chaining
// transport: every datagram in and out passes through it).
class GuardTransportDescriptor : public frtps::ChainingTransportDescriptor {
 public:
  GuardTransportDescriptor(std::shared_ptr<frtps::TransportDescriptorInterface> low_level,
                           std::shared_ptr<GuardState> state)
      : ChainingTransportDescriptor(std::move(low_level)), state(std::move(state)) {}
  frtps::TransportInterface* create_transport() const override;
  std::shared_ptr<GuardState> state;
};

class GuardTransport : public frtps::ChainingTransport {
 public:
  explicit GuardTransport(const GuardTransportDescriptor& descriptor)
      : ChainingTransport(descriptor), descriptor_(descriptor) {}
  frtps::TransportDescriptorInterface* get_configuration() override { return &descriptor_; }

  bool send(eprosima::fastrtps::rtps::SenderResource* low_sender_resource,
            const eprosima::fastrtps::rtps::octet* send_buffer, uint32_t send_buffer_size,
            eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_begin,
            eprosima::fastrtps::rtps::LocatorsIterator* destination_locators_end,
            const std::chrono::steady_clock::time_point& timeout) override {
    if (descriptor_.state->muted.load(std::memory_order_relaxed)) {
      descriptor_.state->sends_muted.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    return low_sender_resource->send(send_buffer, send_buffer_size, destination_locators_begin,
                                     destination_locators_end, timeout);
  }

  void receive(frtps::TransportReceiverInterface* next_receiver,
               const eprosima::fastrtps::rtps::octet* receive_buffer, uint32_t receive_buffer_size,
               const eprosima::fastrtps::rtps::Locator_t& local_locator,
               const eprosima::fastrtps::rtps::Locator_t& remote_locator) override {
    // One per receive thread, so a datagram costs no allocation once it has grown.
    thread_local DatagramFacts facts;
    GuardState& state = *descriptor_.state;
    switch (ClassifyDatagram(receive_buffer, receive_buffer_size, nullptr, &facts, state.secure)) {
      case DatagramVerdict::kServerRelay:
        if (FromServer(remote_locator)) break;
        state.disposes_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      case DatagramVerdict::kParticipantDispose:
        state.disposes_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      case DatagramVerdict::kMalformed:
        state.malformed_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      case DatagramVerdict::kPass: {
        const auto now = std::chrono::steady_clock::now();
        if (!state.announcements.Admit(facts.announcements, now)) {
          state.announcements_dropped.fetch_add(1, std::memory_order_relaxed);
          return;
        }
        if (!state.sequences.Admit(facts.claims, now)) {
          state.jumps_dropped.fetch_add(1, std::memory_order_relaxed);
          return;
        }
        break;
      }
      case DatagramVerdict::kNotRtps:
        break;
    }
    next_receiver->OnDataReceived(receive_buffer, receive_buffer_size, local_locator, remote_locator);
  }

 private:
  // From a configured server's address, or from loopback when servers are configured: a
  // server on this host sends to its local clients from 127.0.0.1, and a loopback source
  // is this host's anyway (servers run without DDS Security, docs/security.md, "Limits").
  bool FromServer(const eprosima::fastrtps::rtps::Locator_t& remote) const {
    const auto& servers = descriptor_.state->server_addresses;
    if (!servers.empty() && remote.address[12] == 127) return true;
    for (const auto& address : servers) {
      if (std::equal(address.begin(), address.end(), remote.address)) return true;
    }
    return false;
  }

  GuardTransportDescriptor descriptor_;
};

frtps::TransportInterface* GuardTransportDescriptor::create_transport() const {
  return new GuardTransport(*this);
}

// Every user transport of the participant behind the guard.
std::shared_ptr<GuardState> Guard(fdds::DomainParticipantQos* qos, bool secure) {
  auto& transports = qos->transport().user_transports;
  if (transports.empty() || qos->transport().use_builtin_transports) return nullptr;
  auto state = std::make_shared<GuardState>();
  state->secure = secure;
  for (const auto& server : qos->wire_protocol().builtin.discovery_config.m_DiscoveryServers) {
    for (const eprosima::fastrtps::rtps::Locator_t& l : server.metatrafficUnicastLocatorList) {
      std::array<uint8_t, 16> address{};
      std::copy(std::begin(l.address), std::end(l.address), address.begin());
      state->server_addresses.push_back(address);
    }
  }
  for (auto& t : transports) t = std::make_shared<GuardTransportDescriptor>(t, state);
  return state;
}

// The test transport drops DATA submessages only (heartbeats, acknacks and discovery pass),
// so a reliable writer repairs the loss: what the reader sees is the repair delay. It keeps
// the profile transport's message size and initial-peer reach.
void UseLossyTransport(int percent, fdds::DomainParticipantQos* qos) {
  auto lossy = std::make_shared<eprosima::fastdds::rtps::test_UDPv4TransportDescriptor>();
  lossy->dropDataMessagesPercentage = static_cast<uint8_t>(std::clamp(percent, 0, 100));
  auto& transports = qos->transport().user_transports;
  if (!transports.empty()) {
    lossy->maxInitialPeersRange = transports.front()->maxInitialPeersRange;
    lossy->maxMessageSize = transports.front()->maxMessageSize;
  }
  transports.clear();
  transports.push_back(lossy);
  qos->transport().use_builtin_transports = false;
  spdlog::warn("fault injection: {}% of outgoing DATA messages are dropped", percent);
}
// Secure participants discover by unicast only. Why: Fast DDS 2.9.1's SecurityManager
// matches a discovered participant's handshake and key exchange endpoints through shared
// temporary proxies (fixed in 2.9.2, eProsima/Fast-DDS#3373); when two receive threads
// (the multicast and the unicast discovery sockets) process participant announcements at
// once, a pair can end up with its handshake or key exchange matched to the wrong peer and
// never see each other's endpoints (measured: 3 of 36 secure start-ups of the 6-participant
// maneuver stalled so, docs/security.md). With no multicast discovery locator, every
// announcement arrives on the one unicast socket. Profiles that set discovery locators
// (a deployment's) are left as they are.
void UseUnicastDiscovery(fdds::DomainParticipantQos* qos) {
  auto& builtin = qos->wire_protocol().builtin;
  if (!builtin.metatrafficMulticastLocatorList.empty() ||
      !builtin.metatrafficUnicastLocatorList.empty()) {
    return;
  }
  eprosima::fastrtps::rtps::Locator_t any;  // UDPv4, port from the domain and participant id
  eprosima::fastrtps::rtps::Locator_t loopback;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(loopback, 127, 0, 0, 1);
  if (builtin.initialPeersList.empty()) {
    // No peers given: this host only, announced to every participant port of the domain
    // in use here (the transport's range; 4 by default is fewer than a stack has).
    builtin.metatrafficUnicastLocatorList.push_back(loopback);
    builtin.initialPeersList.push_back(loopback);
    for (auto& transport : qos->transport().user_transports) {
      using Udp = eprosima::fastdds::rtps::UDPv4TransportDescriptor;
      auto udp = std::dynamic_pointer_cast<Udp>(transport);
      if (udp) udp->maxInitialPeersRange = std::max<uint32_t>(udp->maxInitialPeersRange, 32);
    }
  } else {
    builtin.metatrafficUnicastLocatorList.push_back(any);
  }
}
}  // namespace

Participant::Participant(const ParticipantOptions& options) : options_(options) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  if (!options_.profiles_file.empty()) {
    std::lock_guard<std::mutex> lock(g_profiles_mutex);
    if (g_profiles_loaded != options_.profiles_file) {
      if (factory->load_XML_profiles_file(options_.profiles_file) != ReturnCode_t::RETCODE_OK) {
        throw std::runtime_error("Participant(): cannot load the DDS profiles file '" +
                                 options_.profiles_file + "'");
      }
      g_profiles_loaded = options_.profiles_file;
    }
    if (factory->get_participant_qos_from_profile(options_.participant_profile, qos) !=
        ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("Participant(): profile '" + options_.participant_profile +
                               "' is not in '" + options_.profiles_file + "'");
    }
  }
  qos.name(options_.name);
  if (options_.drop_data_percent > 0) UseLossyTransport(options_.drop_data_percent, &qos);
  if (secure()) {
    security_ = SecurityFilesFor(options_.security_dir,
                                 options_.identity.empty() ? options_.name : options_.identity);
    SecuritySummary summary;
    if (options_.skip_credential_check) {
      spdlog::warn("DDS Security: credentials of '{}' NOT checked (left to the peers)",
                   security_.identity);
    } else {
      summary = CheckSecurityFiles(security_, options_.domain_id);
    }
    for (const auto& [name, value] : SecurityProperties(security_)) {
      qos.properties().properties().emplace_back(name, value);
    }
    UseUnicastDiscovery(&qos);
    spdlog::info("DDS Security on: identity '{}' ({}, certificate valid until {})",
                 security_.identity, summary.subject, summary.not_after);
  }
  guard_ = Guard(&qos, secure());
  // Discovery callbacks are not gated by the mask; none keeps every data callback with
  // the endpoints' own listeners.
  participant_ = factory->create_participant(options_.domain_id, qos, options_.discovery_listener,
                                             fdds::StatusMask::none());
  if (participant_ == nullptr && secure()) {
    // Every credential passed CheckSecurityFiles(): what is left is Fast DDS's own view.
    throw SecurityError("security: Fast DDS refused identity '" + security_.identity + "' (" +
                        security_.certificate + ", " + security_.permissions + ") on domain " +
                        std::to_string(options_.domain_id));
  }
  if (participant_ == nullptr) {
    throw std::runtime_error("Participant(): cannot create a participant on domain " +
                             std::to_string(options_.domain_id));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("Participant(): cannot create the publisher/subscriber");
  }
}

Participant::~Participant() {
  // Writers and readers are owned (and deleted) by their wrappers, which must not outlive
  // this object; whatever is left (topics, publisher, subscriber) goes here.
  participant_->delete_contained_entities();
  if (guard_) {
    // Leave without a departure message (rtps_guard.hpp): peers drop this participant at
    // its lease, and none handles a departure.
    guard_->muted.store(true);
    const uint64_t disposes = guard_->disposes_dropped.load();
    const uint64_t malformed = guard_->malformed_dropped.load();
    const uint64_t jumps = guard_->jumps_dropped.load();
    const uint64_t rewrites = guard_->announcements_dropped.load();
    if (disposes + malformed + jumps + rewrites > 0) {
      spdlog::info("{}: the RTPS guard dropped {} participant departures (peers left at their "
                   "lease), {} malformed datagrams, {} sequence jumps and {} rewritten "
                   "announcements", options_.name, disposes, malformed, jumps, rewrites);
    }
  } else if (g_leave_without_notice) {
    return;  // unguarded, it would announce its departure: left to expire (see the header)
  }
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::GetTopic(const std::string& topic_name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = topics_.find(topic_name);
  if (it != topics_.end()) {
    if (it->second->get_type_name() != type.get_type_name()) {
      throw std::runtime_error("Participant::GetTopic(): topic '" + topic_name + "' has type '" +
                               it->second->get_type_name() + "', not '" +
                               type.get_type_name() + "'");
    }
    return it->second;
  }
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty() &&
      type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("Participant::GetTopic(): cannot register type '" + type_name + "'");
  }
  fdds::Topic* topic = participant_->create_topic(topic_name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) {
    throw std::runtime_error("Participant::GetTopic(): cannot create topic '" + topic_name + "'");
  }
  topics_[topic_name] = topic;
  return topic;
}

std::string Participant::PermissionsRefusal(const std::string& topic_name, bool publish) const {
  return "security: " + security_.permissions + ": identity '" + security_.identity +
         "' may not " + (publish ? "publish" : "subscribe to") + " '" + topic_name +
         "' on domain " + std::to_string(options_.domain_id) + " (Fast DDS refused the " +
         (publish ? "writer" : "reader") + ")";
}

fdds::DataWriterQos Participant::WriterQos(const std::string& profile) const {
  fdds::DataWriterQos qos = publisher_->get_default_datawriter_qos();
  if (!options_.profiles_file.empty() &&
      publisher_->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("Participant::WriterQos(): profile '" + profile + "' is not in '" +
                             options_.profiles_file + "'");
  }
  return qos;
}

fdds::DataReaderQos Participant::ReaderQos(const std::string& profile) const {
  fdds::DataReaderQos qos = subscriber_->get_default_datareader_qos();
  if (!options_.profiles_file.empty() &&
      subscriber_->get_datareader_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("Participant::ReaderQos(): profile '" + profile + "' is not in '" +
                             options_.profiles_file + "'");
  }
  return qos;
}

namespace internal {

bool WaitForCount(const std::atomic<int>& value, int count, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (value.load() < count) {
    if (std::chrono::steady_clock::now() >= end || ShutdownRequested()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

void LogIncompatibleQos(const std::string& topic, const char* side, uint32_t policy_id) {
  // Rare (discovery-time) event: not throttled.
  spdlog::error("{} on '{}' found a peer with incompatible QoS (policy id {}): they will "
                "never match; check deploy/dds_profiles.xml (deadline offered <= requested)",
                side, topic, policy_id);
}

}  // namespace internal
}  // namespace harrier::services
