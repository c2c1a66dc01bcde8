#pragma once
// RAII wrappers over Fast DDS 2.9: the one place in Harrier that touches DDS.
// Constructors throw std::runtime_error("Class(): what and why") on failure; destructors
// delete what they created, so a graceful shutdown removes every entity and peers see the
// writers go at once (measured: ~5 ms ownership hand-over) rather than at lease.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "harrier/services/runtime.hpp"
#include "harrier/services/rtps_guard.hpp"
#include "harrier/services/security.hpp"

namespace harrier::services {

namespace fdds = eprosima::fastdds::dds;

/// A participant behind the guard (rtps_guard.hpp: every profile with user transports)
/// leaves the domain silently when destroyed: its guard is muted, then it is deleted, so
/// peers drop it at its lease (1 s, deploy/dds_profiles.xml); and it never handles a
/// peer's announced departure. From this call on, a participant without a guard is left
/// undeleted instead (it would announce its departure); RunNode() calls it and ends the
/// process with _Exit().
/// Why: Fast DDS 2.9.1 (Debian builds keep asserts) can abort with "Assertion
/// 'GUID_t::unknown() != remote_participant->m_guid'" in PDP::check_remote_participant_
/// liveliness when a process handles a peer's announced departure while that peer's lease
/// timer fires (docs/design.md, "Shutdown, rejoins and the RTPS guard"). If no process announces its departure, no
/// process handles one; a lease expiry is handled inside that timer, with no race. A
/// participant left undeleted, though, lives on with its threads and sockets (a planner
/// that rejoined the domain 100 times held 100 of them, 300 MB): hence the guard.
void LeaveDomainsWithoutNotice();

struct ParticipantOptions {
  int domain_id = 0;
  /// Fast DDS XML profiles (deploy/dds_profiles.xml). Empty: library defaults.
  std::string profiles_file;
  std::string participant_profile = "harrier_participant";
  /// Participant name; also the `source` written into every sample header.
  std::string name = "harrier";
  /// Told of discovery (participants, writers, readers) from the participant's creation
  /// on, so that nothing discovered early is missed; must outlive the participant.
  fdds::DomainParticipantListener* discovery_listener = nullptr;
  /// Fault injection: this share [%] of the participant's outgoing DATA messages is
  /// dropped (Fast DDS's test UDPv4 transport in place of the profile's); 0: none.
  int drop_data_percent = 0;
  /// DDS Security (security.hpp): the credentials directory (deploy/security_setup.sh) and
  /// the identity in it (empty: `name`). Empty directory: plain DDS.
  std::string security_dir;
  std::string identity;
  /// Skip CheckSecurityFiles (harrier_probe --unchecked: an attacker's own program runs no
  /// such check, and what the peers' Fast DDS makes of the credentials is then all there is).
  bool skip_credential_check = false;
};

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  fdds::DomainParticipant* get() const { return participant_; }
  fdds::Publisher* publisher() const { return publisher_; }
  fdds::Subscriber* subscriber() const { return subscriber_; }
  const std::string& name() const { return options_.name; }
  int domain_id() const { return options_.domain_id; }
  bool secure() const { return !options_.security_dir.empty(); }

  /// Why a writer (`publish`) or reader on `topic_name` was refused, in secure mode: the
  /// permissions file and the grant. Thrown by Writer and Reader as a SecurityError.
  std::string PermissionsRefusal(const std::string& topic_name, bool publish) const;

  /// The topic `topic_name` of `type`, registering the type and creating the topic on
  /// first use. Throws on failure.
  fdds::Topic* GetTopic(const std::string& topic_name, fdds::TypeSupport type);

  /// QoS of a writer/reader profile from the XML file; library defaults when no file was
  /// given. Throws when a file was given and the profile is not in it.
  fdds::DataWriterQos WriterQos(const std::string& profile) const;
  fdds::DataReaderQos ReaderQos(const std::string& profile) const;

 private:
  ParticipantOptions options_;
  SecurityFiles security_;  // in secure mode
  std::shared_ptr<GuardState> guard_;  // null: unguarded (no user transports)
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, fdds::Topic*> topics_;
};

/// What the reader knows of a sample besides its data.
struct ReceivedInfo {
  int64_t receive_ns = 0;  // [ns] system clock when the listener took it
  int64_t source_ns = 0;   // [ns] the writer's source timestamp
  fdds::InstanceHandle_t publication_handle;  // which writer (for ownership checks)
};

using QosEditW = std::function<void(fdds::DataWriterQos&)>;
using QosEditR = std::function<void(fdds::DataReaderQos&)>;

namespace internal {
// Counters shared by the typed wrappers, updated from the DDS listener thread.
struct EndpointCounters {
  std::atomic<int> matched{0};
  std::atomic<uint64_t> deadline_missed{0};
  std::atomic<uint64_t> incompatible_qos{0};
};
bool WaitForCount(const std::atomic<int>& value, int count, std::chrono::milliseconds timeout);
void LogIncompatibleQos(const std::string& topic, const char* side, uint32_t policy_id);
}  // namespace internal

/// Typed writer. `PubSubT` is a fastddsgen PubSubType; its `type` must have a
/// `header()` (SampleHeader), which Publish() stamps.
template <typename PubSubT>
class Writer {
 public:
  using Msg = typename PubSubT::type;

  Writer(Participant& participant, const std::string& topic_name, const std::string& profile,
         const QosEditW& edit = nullptr)
      : participant_(participant), topic_name_(topic_name), listener_(this) {
    fdds::Topic* topic = participant.GetTopic(topic_name, fdds::TypeSupport(new PubSubT()));
    fdds::DataWriterQos qos = participant.WriterQos(profile);
    if (edit) edit(qos);
    writer_ = participant.publisher()->create_datawriter(topic, qos, &listener_,
                                                         fdds::StatusMask::all());
    if (writer_ == nullptr) {
      if (participant.secure()) throw SecurityError(participant.PermissionsRefusal(topic_name, true));
      throw std::runtime_error("Writer(): cannot create a writer on '" + topic_name +
                               "' with profile '" + profile + "' (inconsistent QoS?)");
    }
  }
  ~Writer() {
    // A clean stop delivers what was written: the matched readers get up to 200 ms to
    // acknowledge the last reliable samples before the writer and its history go.
    writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 200000000));
    writer_->set_listener(nullptr);
    participant_.publisher()->delete_datawriter(writer_);
  }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Stamps the header (time, next sequence number, participant name) and writes.
  /// Never throws; false when the middleware refused the sample.
  bool Publish(Msg& msg) {
    msg.header().stamp_ns(NowNs());
    msg.header().seq(++seq_);
    msg.header().source(participant_.name());
    return writer_->write(&msg);
  }

  int matched() const { return counters_.matched.load(); }
  uint64_t deadline_missed() const { return counters_.deadline_missed.load(); }
  uint64_t published() const { return seq_; }
  bool WaitForMatched(int count, std::chrono::milliseconds timeout) const {
    return internal::WaitForCount(counters_.matched, count, timeout);
  }
  fdds::DataWriter* get() const { return writer_; }
  const std::string& topic_name() const { return topic_name_; }

 private:
  struct Listener : public fdds::DataWriterListener {
    explicit Listener(Writer* owner) : owner(owner) {}
    void on_publication_matched(fdds::DataWriter*,
                                const fdds::PublicationMatchedStatus& status) override {
      owner->counters_.matched.store(status.current_count);
    }
    void on_offered_deadline_missed(fdds::DataWriter*,
                                    const fdds::OfferedDeadlineMissedStatus& status) override {
      owner->counters_.deadline_missed.store(status.total_count);
    }
    void on_offered_incompatible_qos(fdds::DataWriter*,
                                     const fdds::OfferedIncompatibleQosStatus& status) override {
      owner->counters_.incompatible_qos.store(status.total_count);
      internal::LogIncompatibleQos(owner->topic_name_, "writer", status.last_policy_id);
    }
    Writer* owner;
  };

  Participant& participant_;
  std::string topic_name_;
  Listener listener_;
  internal::EndpointCounters counters_;
  fdds::DataWriter* writer_ = nullptr;
  uint64_t seq_ = 0;
};

template <typename Msg>
struct ReaderCallbacks {
  /// Runs on the DDS listener thread for every valid sample.
  std::function<void(const Msg&, const ReceivedInfo&)> on_sample;
  /// Runs on the listener thread when the requested deadline was missed (total count).
  std::function<void(uint64_t)> on_deadline_missed;
  /// Runs on the listener thread when the number of matched writers changes.
  std::function<void(int)> on_matched;
};

/// Typed reader delivering samples to callbacks on the DDS listener thread.
template <typename PubSubT>
class Reader {
 public:
  using Msg = typename PubSubT::type;

  Reader(Participant& participant, const std::string& topic_name, const std::string& profile,
         ReaderCallbacks<Msg> callbacks, const QosEditR& edit = nullptr)
      : participant_(participant),
        topic_name_(topic_name),
        callbacks_(std::move(callbacks)),
        listener_(this) {
    fdds::Topic* topic = participant.GetTopic(topic_name, fdds::TypeSupport(new PubSubT()));
    fdds::DataReaderQos qos = participant.ReaderQos(profile);
    if (edit) edit(qos);
    reader_ = participant.subscriber()->create_datareader(topic, qos, &listener_,
                                                          fdds::StatusMask::all());
    if (reader_ == nullptr) {
      if (participant.secure()) throw SecurityError(participant.PermissionsRefusal(topic_name, false));
      throw std::runtime_error("Reader(): cannot create a reader on '" + topic_name +
                               "' with profile '" + profile + "' (inconsistent QoS?)");
    }
  }
  ~Reader() {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  int matched() const { return counters_.matched.load(); }
  uint64_t deadline_missed() const { return counters_.deadline_missed.load(); }
  uint64_t received() const { return received_.load(); }
  bool WaitForMatched(int count, std::chrono::milliseconds timeout) const {
    return internal::WaitForCount(counters_.matched, count, timeout);
  }
  fdds::DataReader* get() const { return reader_; }

 private:
  struct Listener : public fdds::DataReaderListener {
    explicit Listener(Reader* owner) : owner(owner) {}
    void on_data_available(fdds::DataReader* reader) override {
      fdds::SampleInfo info;
      while (reader->take_next_sample(&owner->sample_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        owner->received_.fetch_add(1);
        if (!owner->callbacks_.on_sample) continue;
        ReceivedInfo received;
        received.receive_ns = NowNs();
        received.source_ns = static_cast<int64_t>(info.source_timestamp.to_ns());
        received.publication_handle = info.publication_handle;
        owner->callbacks_.on_sample(owner->sample_, received);
      }
    }
    void on_subscription_matched(fdds::DataReader*,
                                 const fdds::SubscriptionMatchedStatus& status) override {
      owner->counters_.matched.store(status.current_count);
      if (owner->callbacks_.on_matched) owner->callbacks_.on_matched(status.current_count);
    }
    void on_requested_deadline_missed(fdds::DataReader*,
                                      const fdds::RequestedDeadlineMissedStatus& status) override {
      owner->counters_.deadline_missed.store(status.total_count);
      if (owner->callbacks_.on_deadline_missed) {
        owner->callbacks_.on_deadline_missed(status.total_count);
      }
    }
    void on_requested_incompatible_qos(
        fdds::DataReader*, const fdds::RequestedIncompatibleQosStatus& status) override {
      owner->counters_.incompatible_qos.store(status.total_count);
      internal::LogIncompatibleQos(owner->topic_name_, "reader", status.last_policy_id);
    }
    Reader* owner;
  };

  Participant& participant_;
  std::string topic_name_;
  ReaderCallbacks<Msg> callbacks_;
  Listener listener_;
  internal::EndpointCounters counters_;
  std::atomic<uint64_t> received_{0};
  Msg sample_;  // reused: take_next_sample writes into it on the listener thread
  fdds::DataReader* reader_ = nullptr;
};

}  // namespace harrier::services
