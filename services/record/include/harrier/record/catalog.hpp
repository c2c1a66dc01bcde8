#pragma once
// The topics a Harrier recorder knows how to capture without compiling in their types:
// name, DDS type name, IDL text (the MCAP schema), whether the type is keyed and where
// its key sits in the CDR payload (a type-agnostic reader must give Fast DDS the right
// instance for every sample, or every sample falls in one instance). No DDS here.
#include <cstdint>
#include <string>
#include <vector>

namespace harrier::record {

struct TopicInfo {
  std::string topic;      // e.g. "harrier/state"
  std::string type_name;  // e.g. "harrier::msg::StateEstimate" (also the MCAP schema name)
  std::string family;     // idl/<family>.idl
  bool keyed = false;
  // Key location for keyed types: a little/big-endian uint32 at this payload offset
  // (bytes from the start of the serialized payload, encapsulation header included).
  // Mission and Trajectory: `@key uint32 vehicle_id` is the first member -> offset 4.
  uint32_t key_offset = 0;
  uint32_t key_size = 0;
  std::string writer_profile;  // deploy/dds_profiles.xml profile of the stack's writers
  // Largest serialized sample accepted [bytes] (all Harrier types are bounded and
  // smaller; record_catalog_test checks it against the generated types).
  uint32_t max_serialized_size = 8192;
};

/// Every topic of the stack (services/topics.hpp), in a fixed order.
const std::vector<TopicInfo>& HarrierTopics();

/// The topic named `topic`, or nullptr.
const TopicInfo* FindTopic(const std::string& topic);

/// Self-contained IDL text of a family (common.idl prepended, #include lines removed),
/// embedded at build time from HARRIER_IDL_DIR. Throws std::invalid_argument if unknown.
const std::string& IdlText(const std::string& family);

/// Shell-style glob match (fnmatch; '*' also crosses '/').
bool GlobMatch(const std::string& pattern, const std::string& text);

/// True if `topic` matches one of `include` (or `include` is empty) and none of `exclude`.
bool Selected(const std::string& topic, const std::vector<std::string>& include,
              const std::vector<std::string>& exclude);

}  // namespace harrier::record
