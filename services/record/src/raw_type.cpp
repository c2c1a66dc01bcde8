#include "harrier/record/raw_type.hpp"

#include <cstring>
#include <stdexcept>

#include <fastrtps/utils/md5.h>

namespace harrier::record {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

RawPubSubType::RawPubSubType(const TopicInfo& info) : info_(info) {
  setName(info.type_name.c_str());
  m_typeSize = info.max_serialized_size;
  m_isGetKeyDefined = info.keyed;
}

bool RawPubSubType::serialize(void* data, SerializedPayload_t* payload) {
  const auto* sample = static_cast<const RawSample*>(data);
  if (sample->bytes.size() < 4 || sample->bytes.size() > payload->max_size) return false;
  std::memcpy(payload->data, sample->bytes.data(), sample->bytes.size());
  payload->length = static_cast<uint32_t>(sample->bytes.size());
  // Encapsulation id, second byte: 0x01 little endian, 0x00 big endian (CDR_LE / CDR_BE).
  payload->encapsulation = (sample->bytes[1] & 0x01) != 0 ? CDR_LE : CDR_BE;
  return true;
}

bool RawPubSubType::deserialize(SerializedPayload_t* payload, void* data) {
  auto* sample = static_cast<RawSample*>(data);
  if (payload->length < 4) return false;
  sample->bytes.assign(payload->data, payload->data + payload->length);
  return true;
}

std::function<uint32_t()> RawPubSubType::getSerializedSizeProvider(void* data) {
  return [data]() { return static_cast<uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
}

void* RawPubSubType::createData() { return new RawSample(); }

void RawPubSubType::deleteData(void* data) { delete static_cast<RawSample*>(data); }

bool RawPubSubType::getKey(void* data, InstanceHandle_t* handle, bool force_md5) {
  if (!m_isGetKeyDefined) return false;
  const auto* sample = static_cast<const RawSample*>(data);
  if (info_.key_size != 4 || sample->bytes.size() < info_.key_offset + info_.key_size) return false;
  const bool little = (sample->bytes[1] & 0x01) != 0;
  const uint8_t* p = sample->bytes.data() + info_.key_offset;
  const uint32_t key = little ? (uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 |
                                 uint32_t{p[3]} << 24)
                              : (uint32_t{p[3]} | uint32_t{p[2]} << 8 | uint32_t{p[1]} << 16 |
                                 uint32_t{p[0]} << 24);
  uint8_t buffer[16] = {};
  buffer[0] = static_cast<uint8_t>(key >> 24);
  buffer[1] = static_cast<uint8_t>(key >> 16);
  buffer[2] = static_cast<uint8_t>(key >> 8);
  buffer[3] = static_cast<uint8_t>(key);
  if (force_md5) {
    MD5 md5;  // fastrtps/utils/md5.h (global namespace), as fastddsgen's getKey uses
    md5.init();
    md5.update(buffer, 4);
    md5.finalize();
    for (int i = 0; i < 16; ++i) handle->value[i] = md5.digest[i];
  } else {
    for (int i = 0; i < 16; ++i) handle->value[i] = buffer[i];
  }
  return true;
}

namespace {

std::string DurationNs(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return "infinite";
  return std::to_string(static_cast<int64_t>(d.seconds) * 1000000000LL + d.nanosec);
}

eprosima::fastrtps::Duration_t ParseDuration(const std::string& key, const std::string& v) {
  if (v == "infinite") return eprosima::fastrtps::c_TimeInfinite;
  try {
    std::size_t used = 0;
    const long long ns = std::stoll(v, &used);
    if (used != v.size() || ns < 0) throw std::invalid_argument("");
    return eprosima::fastrtps::Duration_t(static_cast<int32_t>(ns / 1000000000LL),
                                          static_cast<uint32_t>(ns % 1000000000LL));
  } catch (const std::exception&) {
    throw std::invalid_argument("QosFromMetadata(): " + key + " = '" + v +
                                "': not a duration in ns or 'infinite'");
  }
}

uint32_t ParseU32(const std::string& key, const std::string& v) {
  try {
    std::size_t used = 0;
    const unsigned long n = std::stoul(v, &used);
    if (used != v.size() || n > 0xFFFFFFFFUL) throw std::invalid_argument("");
    return static_cast<uint32_t>(n);
  } catch (const std::exception&) {
    throw std::invalid_argument("QosFromMetadata(): " + key + " = '" + v +
                                "': not an unsigned 32-bit integer");
  }
}

[[noreturn]] void BadValue(const std::string& key, const std::string& v, const char* allowed) {
  throw std::invalid_argument("QosFromMetadata(): " + key + " = '" + v + "': must be one of " +
                              allowed);
}

}  // namespace

std::map<std::string, std::string> QosToMetadata(const fdds::DataWriterQos& qos,
                                                 const TopicInfo& info) {
  std::map<std::string, std::string> m;
  m["reliability"] = qos.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS ? "RELIABLE"
                                                                               : "BEST_EFFORT";
  switch (qos.durability().kind) {
    case fdds::VOLATILE_DURABILITY_QOS: m["durability"] = "VOLATILE"; break;
    case fdds::TRANSIENT_LOCAL_DURABILITY_QOS: m["durability"] = "TRANSIENT_LOCAL"; break;
    case fdds::TRANSIENT_DURABILITY_QOS: m["durability"] = "TRANSIENT"; break;
    case fdds::PERSISTENT_DURABILITY_QOS: m["durability"] = "PERSISTENT"; break;
  }
  m["history"] = qos.history().kind == fdds::KEEP_ALL_HISTORY_QOS ? "KEEP_ALL" : "KEEP_LAST";
  m["history_depth"] = std::to_string(qos.history().depth);
  m["deadline_ns"] = DurationNs(qos.deadline().period);
  m["ownership"] = qos.ownership().kind == fdds::EXCLUSIVE_OWNERSHIP_QOS ? "EXCLUSIVE" : "SHARED";
  m["ownership_strength"] = std::to_string(qos.ownership_strength().value);
  m["keyed"] = info.keyed ? "true" : "false";
  if (info.keyed) {
    m["key_offset"] = std::to_string(info.key_offset);
    m["key_size"] = std::to_string(info.key_size);
  }
  m["max_serialized_size"] = std::to_string(info.max_serialized_size);
  m["qos_profile"] = info.writer_profile;
  return m;
}

fdds::DataWriterQos QosFromMetadata(const std::map<std::string, std::string>& metadata) {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  for (const auto& [key, v] : metadata) {
    if (key == "reliability") {
      if (v == "RELIABLE") qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      else if (v == "BEST_EFFORT") qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
      else BadValue(key, v, "RELIABLE, BEST_EFFORT");
    } else if (key == "durability") {
      if (v == "VOLATILE") qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      else if (v == "TRANSIENT_LOCAL") qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      else if (v == "TRANSIENT") qos.durability().kind = fdds::TRANSIENT_DURABILITY_QOS;
      else if (v == "PERSISTENT") qos.durability().kind = fdds::PERSISTENT_DURABILITY_QOS;
      else BadValue(key, v, "VOLATILE, TRANSIENT_LOCAL, TRANSIENT, PERSISTENT");
    } else if (key == "history") {
      if (v == "KEEP_LAST") qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      else if (v == "KEEP_ALL") qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
      else BadValue(key, v, "KEEP_LAST, KEEP_ALL");
    } else if (key == "history_depth") {
      qos.history().depth = static_cast<int32_t>(ParseU32(key, v));
    } else if (key == "deadline_ns") {
      qos.deadline().period = ParseDuration(key, v);
    } else if (key == "ownership") {
      if (v == "SHARED") qos.ownership().kind = fdds::SHARED_OWNERSHIP_QOS;
      else if (v == "EXCLUSIVE") qos.ownership().kind = fdds::EXCLUSIVE_OWNERSHIP_QOS;
      else BadValue(key, v, "SHARED, EXCLUSIVE");
    } else if (key == "ownership_strength") {
      qos.ownership_strength().value = ParseU32(key, v);
    }
    // Other keys (keyed, key layout, profile name) describe the type, not the QoS.
  }
  return qos;
}

TopicInfo TopicInfoFromMetadata(const std::string& topic, const std::string& type_name,
                                const std::map<std::string, std::string>& metadata) {
  TopicInfo info;
  info.topic = topic;
  info.type_name = type_name;
  const auto get = [&metadata](const char* k) {
    const auto it = metadata.find(k);
    return it == metadata.end() ? std::string() : it->second;
  };
  const std::string keyed = get("keyed");
  if (keyed != "true" && keyed != "false") {
    throw std::invalid_argument("TopicInfoFromMetadata(): channel '" + topic +
                                "': metadata keyed = '" + keyed + "': must be true or false");
  }
  info.keyed = keyed == "true";
  if (info.keyed) {
    info.key_offset = ParseU32("key_offset", get("key_offset"));
    info.key_size = ParseU32("key_size", get("key_size"));
    if (info.key_size != 4) {
      throw std::invalid_argument("TopicInfoFromMetadata(): channel '" + topic +
                                  "': key_size = " + std::to_string(info.key_size) +
                                  ": only a uint32 key (4) is supported");
    }
  }
  const std::string max_size = get("max_serialized_size");
  if (!max_size.empty()) info.max_serialized_size = ParseU32("max_serialized_size", max_size);
  info.writer_profile = get("qos_profile");
  return info;
}

}  // namespace harrier::record
