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
  const std::string prefix = PrefixOf(info.info.m_guid);
  std::lock_guard<std::mutex> lock(mutex_);
  if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) {
    const std::string name = info.info.m_participantName.to_string();
    names_[prefix] = name;
    last_discovered_ns_[name] = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                    std::chrono::system_clock::now().time_since_epoch())
                                    .count();
    // Endpoints that arrived before their participant (a server may relay them so).
    for (const auto& [topic, writer] : pending_[prefix]) endpoints_.insert({name, topic, writer});
    pending_.erase(prefix);
  } else if (info.status == rtps::ParticipantDiscoveryInfo::REMOVED_PARTICIPANT ||
             info.status == rtps::ParticipantDiscoveryInfo::DROPPED_PARTICIPANT) {
    const auto it = names_.find(prefix);
    if (it == names_.end()) return;
    for (auto e = endpoints_.begin(); e != endpoints_.end();) {
      e = std::get<0>(*e) == it->second ? endpoints_.erase(e) : std::next(e);
    }
    names_.erase(it);
  }
}

void DiscoveryWatch::on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                             rtps::ReaderDiscoveryInfo&& info) {
  const bool alive = info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER;
  const bool gone = info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER;
  if (alive || gone) Update(PrefixOf(info.info.guid()), info.info.topicName().to_string(), false, alive);
}

void DiscoveryWatch::on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                            rtps::WriterDiscoveryInfo&& info) {
  const bool alive = info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER;
  const bool gone = info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER;
  if (alive || gone) Update(PrefixOf(info.info.guid()), info.info.topicName().to_string(), true, alive);
}

void DiscoveryWatch::Update(const std::string& prefix, const std::string& topic, bool writer,
                            bool alive) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto name = names_.find(prefix);
  if (name == names_.end()) {
    if (alive) pending_[prefix].emplace_back(topic, writer);
    return;
  }
  const Endpoint e{name->second, topic, writer};
  if (alive) {
    endpoints_.insert(e);
  } else if (const auto it = endpoints_.find(e); it != endpoints_.end()) {
    endpoints_.erase(it);
  }
}

std::vector<DiscoveryWatch::Endpoint> DiscoveryWatch::Missing(
    const std::vector<Endpoint>& expected) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Endpoint> missing;
  for (const Endpoint& e : expected) {
    if (endpoints_.count(e) == 0) missing.push_back(e);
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
