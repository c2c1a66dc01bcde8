// Type-agnostic DDS type and topic catalogue against the generated (typed) code: same
// type names, keyed kinds, instance handles and bytes; the embedded IDL describes them.
#include <gtest/gtest.h>

#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/msg/trajectoryPubSubTypes.h"
#include "harrier/record/catalog.hpp"
#include "harrier/record/raw_type.hpp"

namespace harrier::record {
namespace {

using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
namespace fdds = eprosima::fastdds::dds;

template <typename PubSubT>
void ExpectCatalogMatches(const std::string& topic) {
  PubSubT typed;
  const TopicInfo* info = FindTopic(topic);
  ASSERT_NE(info, nullptr) << topic;
  EXPECT_EQ(info->type_name, typed.getName());
  EXPECT_EQ(info->keyed, typed.m_isGetKeyDefined) << topic;
  EXPECT_LE(typed.m_typeSize, info->max_serialized_size) << topic;
  const std::string& idl = IdlText(info->family);
  const std::string short_name = info->type_name.substr(info->type_name.rfind(':') + 1);
  EXPECT_NE(idl.find("struct " + short_name + " {"), std::string::npos) << topic;
  EXPECT_NE(idl.find("struct SampleHeader {"), std::string::npos) << topic;
  EXPECT_EQ(idl.find("#include"), std::string::npos) << topic;
  if (info->keyed) {
    // The key is the first member, right after the encapsulation header.
    const std::size_t s = idl.find("struct " + short_name + " {");
    const std::size_t first = idl.find_first_not_of(" \n", idl.find('{', s) + 1);
    EXPECT_EQ(idl.compare(first, 15, "@key uint32 veh"), 0) << topic;
  } else {
    EXPECT_EQ(idl.find("@key", idl.find("struct " + short_name + " {")), std::string::npos);
  }
}

TEST(RecordCatalogTest, MatchesTheGeneratedTypes) {
  ExpectCatalogMatches<msg::MeasurementPubSubType>("harrier/measurement");
  ExpectCatalogMatches<msg::TruthPubSubType>("harrier/truth");
  ExpectCatalogMatches<msg::CommandPubSubType>("harrier/command");
  ExpectCatalogMatches<msg::StateEstimatePubSubType>("harrier/state");
  ExpectCatalogMatches<msg::MissionPubSubType>("harrier/mission");
  ExpectCatalogMatches<msg::TrajectoryPubSubType>("harrier/trajectory");
  ExpectCatalogMatches<msg::PlannerStatusPubSubType>("harrier/planner_status");
  ExpectCatalogMatches<msg::CustomizationPubSubType>("harrier/customization");
  ExpectCatalogMatches<msg::CustomizationPubSubType>("harrier/customization_in_force");
  EXPECT_EQ(HarrierTopics().size(), 9u);
  EXPECT_EQ(FindTopic("harrier/nope"), nullptr);
  EXPECT_THROW(IdlText("nope"), std::invalid_argument);
}

TEST(RecordCatalogTest, IncludeExcludePatterns) {
  EXPECT_TRUE(Selected("harrier/state", {}, {}));
  EXPECT_TRUE(Selected("harrier/state", {"harrier/*"}, {}));
  EXPECT_FALSE(Selected("harrier/state", {"harrier/*"}, {"*/state"}));
  EXPECT_FALSE(Selected("harrier/truth", {"harrier/state", "harrier/command"}, {}));
  EXPECT_TRUE(Selected("harrier/command", {"harrier/state", "harrier/command"}, {}));
}

// Serializes `msg` with the typed PubSubType into a payload.
template <typename PubSubT>
SerializedPayload_t Serialize(PubSubT& type, typename PubSubT::type& msg) {
  SerializedPayload_t payload(type.m_typeSize);
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return payload;
}

template <typename PubSubT>
void ExpectSameKey(typename PubSubT::type& msg, const std::string& topic) {
  PubSubT typed;
  RawPubSubType raw(*FindTopic(topic));
  SerializedPayload_t payload = Serialize(typed, msg);
  RawSample sample;
  ASSERT_TRUE(raw.deserialize(&payload, &sample));
  for (bool md5 : {false, true}) {
    InstanceHandle_t a;
    InstanceHandle_t b;
    ASSERT_TRUE(typed.getKey(&msg, &a, md5));
    ASSERT_TRUE(raw.getKey(&sample, &b, md5));
    EXPECT_EQ(a, b) << topic << " md5 " << md5;
  }
}

TEST(RawTypeTest, KeyHandlesMatchTheGeneratedCode) {
  msg::Mission mission;
  mission.vehicle_id(0x01020304u);
  mission.mission_id(9);
  ExpectSameKey<msg::MissionPubSubType>(mission, "harrier/mission");
  msg::Trajectory trajectory;
  trajectory.vehicle_id(7);
  trajectory.knots({0.0, 1.0, 2.0});
  ExpectSameKey<msg::TrajectoryPubSubType>(trajectory, "harrier/trajectory");
  RawPubSubType unkeyed(*FindTopic("harrier/state"));
  RawSample s;
  InstanceHandle_t h;
  EXPECT_FALSE(unkeyed.getKey(&s, &h, false));
}

TEST(RawTypeTest, BytesRoundTripIntoTypedDecoding) {
  // Given a typed sample serialized to bytes and carried by the raw type
  msg::StateEstimatePubSubType typed;
  RawPubSubType raw(*FindTopic("harrier/state"));
  msg::StateEstimate in;
  in.header().seq(42);
  in.header().source("estimator");
  in.state()[2] = 1.5;
  in.covariance()[35] = 0.25;
  SerializedPayload_t payload = Serialize(typed, in);
  RawSample sample;
  ASSERT_TRUE(raw.deserialize(&payload, &sample));
  EXPECT_EQ(sample.bytes.size(), payload.length);
  EXPECT_EQ(raw.getSerializedSizeProvider(&sample)(), payload.length);
  // When the raw type writes them again
  SerializedPayload_t replayed(raw.m_typeSize);
  ASSERT_TRUE(raw.serialize(&sample, &replayed));
  // Then the typed code decodes the same sample
  msg::StateEstimate out;
  ASSERT_TRUE(typed.deserialize(&replayed, &out));
  EXPECT_EQ(out, in);
  // And a payload too short for the encapsulation is refused
  RawSample tiny;
  tiny.bytes = {0, 1};
  EXPECT_FALSE(raw.serialize(&tiny, &replayed));
}

TEST(QosMetadataTest, RoundTripAndBadValues) {
  fdds::DataWriterQos qos;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 3;
  qos.deadline().period = eprosima::fastrtps::Duration_t(0, 10000000);
  qos.ownership().kind = fdds::EXCLUSIVE_OWNERSHIP_QOS;
  qos.ownership_strength().value = 20;
  const TopicInfo& info = *FindTopic("harrier/trajectory");
  const auto md = QosToMetadata(qos, info);
  const fdds::DataWriterQos back = QosFromMetadata(md);
  EXPECT_EQ(back.reliability().kind, qos.reliability().kind);
  EXPECT_EQ(back.durability().kind, qos.durability().kind);
  EXPECT_EQ(back.history().depth, 3);
  EXPECT_EQ(back.deadline().period, qos.deadline().period);
  EXPECT_EQ(back.ownership().kind, qos.ownership().kind);
  EXPECT_EQ(back.ownership_strength().value, 20u);
  const TopicInfo rebuilt = TopicInfoFromMetadata(info.topic, info.type_name, md);
  EXPECT_TRUE(rebuilt.keyed);
  EXPECT_EQ(rebuilt.key_offset, 4u);
  auto bad = md;
  bad["durability"] = "FOREVER";
  EXPECT_THROW(QosFromMetadata(bad), std::invalid_argument);
  bad = md;
  bad["keyed"] = "maybe";
  EXPECT_THROW(TopicInfoFromMetadata(info.topic, info.type_name, bad), std::invalid_argument);
}

}  // namespace
}  // namespace harrier::record
