#pragma once
// What a participant has discovered of the rest of the domain: participants by name and
// their endpoints by topic, for the bring-up's "fully discovered" check. Fast DDS calls it
// from its discovery threads; the queries take a copy under the lock.
#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace harrier::launch {

class DiscoveryWatch : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  /// An endpoint as the watch names it: participant name, topic, writer or reader.
  using Endpoint = std::tuple<std::string, std::string, bool>;

  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;

  /// What the listener calls, by GUID prefix (a process that joins again, or restarts, is
  /// a new participant of the same name: its endpoints stay when the old one goes).
  void OnParticipant(const std::string& prefix, const std::string& name, bool alive);
  void OnEndpoint(const std::string& prefix, const std::string& topic, bool writer, bool alive);

  /// Of `expected`, those not discovered (now alive).
  std::vector<Endpoint> Missing(const std::vector<Endpoint>& expected) const;
  /// Names of the participants alive now.
  std::set<std::string> Participants() const;
  /// Per participant name, when one of that name was last discovered (system clock, ns):
  /// a restarted process is a new participant, so this tells whether it joined again.
  std::map<std::string, int64_t> LastDiscovered() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::string> names_;      // GUID prefix -> participant name
  std::map<std::string, int64_t> last_discovered_ns_;
  // Alive, one entry per remote endpoint (topic, writer), by GUID prefix.
  std::map<std::string, std::multiset<std::pair<std::string, bool>>> endpoints_;
  std::map<std::string, std::vector<std::pair<std::string, bool>>> pending_;  // before its participant
};

}  // namespace harrier::launch
