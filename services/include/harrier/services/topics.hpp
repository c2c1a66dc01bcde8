#pragma once
// Topic names and the XML QoS profile of each endpoint (deploy/dds_profiles.xml).
namespace harrier::services::topics {

inline constexpr char kMeasurement[] = "harrier/measurement";
inline constexpr char kTruth[] = "harrier/truth";
inline constexpr char kCommand[] = "harrier/command";
inline constexpr char kState[] = "harrier/state";
inline constexpr char kMission[] = "harrier/mission";
inline constexpr char kTrajectory[] = "harrier/trajectory";
inline constexpr char kPlannerStatus[] = "harrier/planner_status";
inline constexpr char kCustomization[] = "harrier/customization";
// The version each planner has in force, with its content (customization.idl): what a
// process or console that joins later builds on, whoever sent it.
inline constexpr char kCustomizationInForce[] = "harrier/customization_in_force";
// Clock offset round trips between a console and the host launchers (clock.idl).
inline constexpr char kClockPing[] = "harrier/clock_ping";
inline constexpr char kClockPong[] = "harrier/clock_pong";

// Profiles are named "<topic>_writer" / "<topic>_reader" after the last path part.
inline constexpr char kMeasurementWriter[] = "measurement_writer";
inline constexpr char kMeasurementReader[] = "measurement_reader";
inline constexpr char kTruthWriter[] = "truth_writer";
inline constexpr char kTruthReader[] = "truth_reader";
inline constexpr char kCommandWriter[] = "command_writer";
inline constexpr char kCommandReader[] = "command_reader";
inline constexpr char kStateWriter[] = "state_writer";
inline constexpr char kStateReader[] = "state_reader";
inline constexpr char kMissionWriter[] = "mission_writer";
inline constexpr char kMissionReader[] = "mission_reader";
inline constexpr char kTrajectoryWriter[] = "trajectory_writer";
inline constexpr char kTrajectoryReader[] = "trajectory_reader";
inline constexpr char kPlannerStatusWriter[] = "planner_status_writer";
inline constexpr char kPlannerStatusReader[] = "planner_status_reader";
inline constexpr char kCustomizationWriter[] = "customization_writer";
inline constexpr char kCustomizationReader[] = "customization_reader";
inline constexpr char kCustomizationInForceWriter[] = "customization_in_force_writer";
inline constexpr char kCustomizationInForceReader[] = "customization_in_force_reader";
inline constexpr char kClockWriter[] = "clock_writer";  // both clock topics
inline constexpr char kClockReader[] = "clock_reader";

}  // namespace harrier::services::topics
