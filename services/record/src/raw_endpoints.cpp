#include "harrier/record/raw_endpoints.hpp"

#include <thread>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "harrier/services/runtime.hpp"

namespace harrier::record {

using eprosima::fastrtps::types::ReturnCode_t;

RawReader::RawReader(services::Participant& participant, const TopicInfo& info,
                     const fdds::DataReaderQos& qos, OnSample on_sample)
    : participant_(participant), info_(info), on_sample_(std::move(on_sample)), listener_(this) {
  fdds::Topic* topic =
      participant.GetTopic(info.topic, fdds::TypeSupport(new RawPubSubType(info)));
  reader_ = participant.subscriber()->create_datareader(topic, qos, &listener_,
                                                        fdds::StatusMask::all());
  if (reader_ == nullptr) {
    throw std::runtime_error("RawReader(): cannot create a reader on '" + info.topic +
                             "' (inconsistent QoS?)");
  }
}

RawReader::~RawReader() {
  reader_->set_listener(nullptr);
  participant_.subscriber()->delete_datareader(reader_);
}

void RawReader::Listener::on_data_available(fdds::DataReader* reader) {
  fdds::SampleInfo info;
  while (reader->take_next_sample(&owner->sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    const int64_t receive_ns = services::NowNs();
    owner->received_.fetch_add(1);
    owner->on_sample_(owner->sample_, receive_ns,
                      static_cast<int64_t>(info.source_timestamp.to_ns()));
  }
}

void RawReader::Listener::on_subscription_matched(fdds::DataReader*,
                                                  const fdds::SubscriptionMatchedStatus& status) {
  owner->matched_.store(status.current_count);
}

void RawReader::Listener::on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) {
  owner->lost_.store(static_cast<uint64_t>(status.total_count));
}

void RawReader::Listener::on_sample_rejected(fdds::DataReader*,
                                             const fdds::SampleRejectedStatus& status) {
  owner->rejected_.store(static_cast<uint64_t>(status.total_count));
}

void RawReader::Listener::on_requested_incompatible_qos(
    fdds::DataReader*, const fdds::RequestedIncompatibleQosStatus& status) {
  services::internal::LogIncompatibleQos(owner->info_.topic, "recorder reader",
                                         status.last_policy_id);
}

RawWriter::RawWriter(services::Participant& participant, const TopicInfo& info,
                     const fdds::DataWriterQos& qos)
    : participant_(participant), info_(info), listener_(this) {
  fdds::Topic* topic =
      participant.GetTopic(info.topic, fdds::TypeSupport(new RawPubSubType(info)));
  writer_ = participant.publisher()->create_datawriter(topic, qos, &listener_,
                                                       fdds::StatusMask::all());
  if (writer_ == nullptr) {
    throw std::runtime_error("RawWriter(): cannot create a writer on '" + info.topic +
                             "' with the recorded QoS");
  }
}

RawWriter::~RawWriter() {
  writer_->set_listener(nullptr);
  participant_.publisher()->delete_datawriter(writer_);
}

bool RawWriter::WaitForMatched(int count, std::chrono::milliseconds timeout) const {
  return services::internal::WaitForCount(matched_, count, timeout);
}

bool RawWriter::WaitForAcknowledgments(std::chrono::milliseconds timeout) {
  const auto ms = timeout.count();
  return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(
             static_cast<int32_t>(ms / 1000), static_cast<uint32_t>((ms % 1000) * 1000000))) ==
         ReturnCode_t::RETCODE_OK;
}

}  // namespace harrier::record
