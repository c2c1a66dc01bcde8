#pragma once
// A type-agnostic Fast DDS TopicDataType: samples are the serialized CDR bytes (with the
// 4-byte encapsulation header), copied in and out of SerializedPayload_t. Registered under
// the real type name it matches typed writers and readers (measured on Fast DDS 2.9.1,
// with and without TypeObject), so the recorder and replayer need no generated code. The
// keyed/unkeyed kind must match the real type, and getKey() must find the key in the
// bytes: the TopicInfo says where (a uint32 at a fixed offset, as in every keyed Harrier
// type).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>

#include "harrier/record/catalog.hpp"

namespace harrier::record {

/// One sample as bytes.
struct RawSample {
  std::vector<uint8_t> bytes;  // encapsulation header + CDR body
};

class RawPubSubType : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit RawPubSubType(const TopicInfo& info);

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  /// Same instance handle as fastddsgen's getKey: the key members serialised big endian
  /// into a zeroed 16-byte buffer (MD5 when force_md5 or the key exceeds 16 bytes).
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle,
              bool force_md5) override;

 private:
  TopicInfo info_;
};

/// Channel metadata describing a writer's QoS (and the key layout), as recorded.
std::map<std::string, std::string> QosToMetadata(const eprosima::fastdds::dds::DataWriterQos& qos,
                                                 const TopicInfo& info);
/// The writer QoS recorded in a channel's metadata (defaults for absent keys). Throws
/// std::invalid_argument("QosFromMetadata(): key = value: ...") on a bad value.
eprosima::fastdds::dds::DataWriterQos QosFromMetadata(
    const std::map<std::string, std::string>& metadata);
/// A TopicInfo rebuilt from a channel (topic, schema name, metadata) for replay.
TopicInfo TopicInfoFromMetadata(const std::string& topic, const std::string& type_name,
                                const std::map<std::string, std::string>& metadata);

}  // namespace harrier::record
