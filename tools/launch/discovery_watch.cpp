#include "discovery_watch.hpp"

#include <chrono>
#include <sstream>

namespace harrier::launch {
namespace {

namespace rtps = eprosima::fastrtps::rtps;

std::string PrefixOf(const rtps::GUID_t& guid) {
  std::ostringstream s;
  s << guid.guidPrefix;
  return s.str();
}

}  // namespace

void DiscoveryWatch::on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                              rtps::ParticipantDiscoveryInfo&& info) {
  const bool alive = info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT;
  const bool gone = info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
                    info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT;
  if (alive || gone) {
    OnParticipant(PrefixOf(info.info.m_guid), info.info.m_participantName.to_string(), alive);
  }
}

void DiscoveryWatch::on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                             rtps::ReaderDiscoveryInfo&& info) {
  const bool alive = info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER;
  const bool gone = info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER;
  if (alive || gone) OnEndpoint(PrefixOf(info.info.guid()), info.info.topicName().to_string(), false, alive);
}

void DiscoveryWatch::on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                            rtps::WriterDiscoveryInfo&& info) {
  const bool alive = info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER;
  const bool gone = info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER;
  if (alive || gone) OnEndpoint(PrefixOf(info.info.guid()), info.info.topicName().to_string(), true, alive);
}

void DiscoveryWatch::OnParticipant(const std::string& prefix, const std::string& name, bool alive) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (alive) {
    names_[prefix] = name;
    last_discovered_ns_[name] = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
    // Endpoints that arrived before their participant (a server may relay them so).
    for (const auto& [topic, writer] : pending_[prefix]) endpoints_[prefix].insert({topic, writer});
    pending_.erase(prefix);
    return;
  }
  // Only this participant's endpoints go: another of the same name (the process joined
  // again) keeps its own.
  names_.erase(prefix);
  endpoints_.erase(prefix);
  pending_.erase(prefix);
}

void DiscoveryWatch::OnEndpoint(const std::string& prefix, const std::string& topic, bool writer,
                                bool alive) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (names_.count(prefix) == 0) {
    if (alive) pending_[prefix].emplace_back(topic, writer);
    return;
  }
  auto& mine = endpoints_[prefix];
  if (alive) {
    mine.insert({topic, writer});
  } else if (const auto it = mine.find({topic, writer}); it != mine.end()) {
    mine.erase(it);
  }
}

std::vector<DiscoveryWatch::Endpoint> DiscoveryWatch::Missing(
    const std::vector<Endpoint>& expected) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Endpoint> missing;
  for (const Endpoint& e : expected) {
    const auto& [name, topic, writer] = e;
    bool found = false;
    for (const auto& [prefix, participant] : names_) {
      if (participant != name) continue;
      const auto it = endpoints_.find(prefix);
      found = found || (it != endpoints_.end() && it->second.count({topic, writer}) > 0);
    }
    if (!found) missing.push_back(e);
  }
  return missing;
}

std::map<std::string, int64_t> DiscoveryWatch::LastDiscovered() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_discovered_ns_;
}

std::set<std::string> DiscoveryWatch::Participants() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::set<std::string> out;
  for (const auto& [prefix, name] : names_) out.insert(name);
  return out;
}

}  // namespace harrier::launch
