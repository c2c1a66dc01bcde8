#include "harrier/record/catalog.hpp"

#include <fnmatch.h>

#include <stdexcept>

#include "harrier/record/idl_texts.hpp"
#include "harrier/services/topics.hpp"

namespace harrier::record {

namespace topics = services::topics;

const std::vector<TopicInfo>& HarrierTopics() {
  static const std::vector<TopicInfo> kTopics = [] {
    std::vector<TopicInfo> t;
    auto add = [&t](const char* topic, const char* type, const char* family, const char* profile,
                    bool keyed) {
      TopicInfo i;
      i.topic = topic;
      i.type_name = type;
      i.family = family;
      i.writer_profile = profile;
      i.keyed = keyed;
      if (keyed) {  // `@key uint32 vehicle_id` first, right after the encapsulation
        i.key_offset = 4;
        i.key_size = 4;
      }
      t.push_back(i);
    };
    add(topics::kMeasurement, "harrier::msg::Measurement", "measurement",
        topics::kMeasurementWriter, false);
    add(topics::kTruth, "harrier::msg::Truth", "measurement", topics::kTruthWriter, false);
    add(topics::kCommand, "harrier::msg::Command", "command", topics::kCommandWriter, false);
    add(topics::kState, "harrier::msg::StateEstimate", "state", topics::kStateWriter, false);
    add(topics::kMission, "harrier::msg::Mission", "mission", topics::kMissionWriter, true);
    add(topics::kTrajectory, "harrier::msg::Trajectory", "trajectory",
        topics::kTrajectoryWriter, true);
    add(topics::kPlannerStatus, "harrier::msg::PlannerStatus", "planner_status",
        topics::kPlannerStatusWriter, false);
    add(topics::kCustomization, "harrier::msg::Customization", "customization",
        topics::kCustomizationWriter, true);
    add(topics::kCustomizationInForce, "harrier::msg::Customization", "customization",
        topics::kCustomizationInForceWriter, true);
    return t;
  }();
  return kTopics;
}

const TopicInfo* FindTopic(const std::string& topic) {
  for (const TopicInfo& t : HarrierTopics()) {
    if (t.topic == topic) return &t;
  }
  return nullptr;
}

const std::string& IdlText(const std::string& family) {
  const auto& texts = generated::IdlTexts();
  const auto it = texts.find(family);
  if (it == texts.end()) throw std::invalid_argument("IdlText(): no IDL family '" + family + "'");
  return it->second;
}

bool GlobMatch(const std::string& pattern, const std::string& text) {
  return fnmatch(pattern.c_str(), text.c_str(), 0) == 0;
}

bool Selected(const std::string& topic, const std::vector<std::string>& include,
              const std::vector<std::string>& exclude) {
  bool in = include.empty();
  for (const std::string& p : include) in = in || GlobMatch(p, topic);
  if (!in) return false;
  for (const std::string& p : exclude) {
    if (GlobMatch(p, topic)) return false;
  }
  return true;
}

}  // namespace harrier::record
