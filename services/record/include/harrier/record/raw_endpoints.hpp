#pragma once
// RAII reader and writer of raw CDR samples on one topic (RawPubSubType), in the manner of
// services/dds.hpp: constructors throw std::runtime_error("Class(): what and why"),
// destructors delete the entity.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include "harrier/record/raw_type.hpp"
#include "harrier/services/dds.hpp"

namespace harrier::record {

namespace fdds = eprosima::fastdds::dds;

/// Takes every sample of a topic as bytes and hands it to `on_sample` on the DDS listener
/// thread, with the receive time [ns, system clock] and the writer's source timestamp.
class RawReader {
 public:
  using OnSample = std::function<void(const RawSample&, int64_t receive_ns, int64_t source_ns)>;

  RawReader(services::Participant& participant, const TopicInfo& info,
            const fdds::DataReaderQos& qos, OnSample on_sample);
  ~RawReader();
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;

  const TopicInfo& info() const { return info_; }
  uint64_t received() const { return received_.load(); }
  /// Samples the middleware reports lost before they reached this reader.
  uint64_t lost() const { return lost_.load(); }
  uint64_t rejected() const { return rejected_.load(); }
  int matched() const { return matched_.load(); }

 private:
  struct Listener : public fdds::DataReaderListener {
    explicit Listener(RawReader* owner) : owner(owner) {}
    void on_data_available(fdds::DataReader* reader) override;
    void on_subscription_matched(fdds::DataReader*,
                                 const fdds::SubscriptionMatchedStatus& status) override;
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) override;
    void on_sample_rejected(fdds::DataReader*, const fdds::SampleRejectedStatus& status) override;
    void on_requested_incompatible_qos(fdds::DataReader*,
                                       const fdds::RequestedIncompatibleQosStatus& status) override;
    RawReader* owner;
  };

  services::Participant& participant_;
  TopicInfo info_;
  OnSample on_sample_;
  Listener listener_;
  std::atomic<uint64_t> received_{0};
  std::atomic<uint64_t> lost_{0};
  std::atomic<uint64_t> rejected_{0};
  std::atomic<int> matched_{0};
  RawSample sample_;  // reused on the listener thread
  fdds::DataReader* reader_ = nullptr;
};

/// Publishes byte samples on a topic with a given (recorded) QoS.
class RawWriter {
 public:
  RawWriter(services::Participant& participant, const TopicInfo& info,
            const fdds::DataWriterQos& qos);
  ~RawWriter();
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  /// Never throws; false when the middleware refused the sample.
  bool Write(RawSample& sample) { return writer_->write(&sample); }
  int matched() const { return matched_.load(); }
  bool WaitForMatched(int count, std::chrono::milliseconds timeout) const;
  /// Waits until every reliable reader acknowledged what was written.
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout);
  const TopicInfo& info() const { return info_; }

 private:
  struct Listener : public fdds::DataWriterListener {
    explicit Listener(RawWriter* owner) : owner(owner) {}
    void on_publication_matched(fdds::DataWriter*,
                                const fdds::PublicationMatchedStatus& status) override {
      owner->matched_.store(status.current_count);
    }
    void on_offered_incompatible_qos(fdds::DataWriter*,
                                     const fdds::OfferedIncompatibleQosStatus& status) override {
      services::internal::LogIncompatibleQos(owner->info_.topic, "replay writer",
                                             status.last_policy_id);
    }
    RawWriter* owner;
  };

  services::Participant& participant_;
  TopicInfo info_;
  Listener listener_;
  std::atomic<int> matched_{0};
  fdds::DataWriter* writer_ = nullptr;
};

}  // namespace harrier::record
