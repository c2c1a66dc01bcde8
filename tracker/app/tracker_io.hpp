#pragma once
// The tracker node's edges: the DDS samples as the core's types and back, and the core's
// outcomes as log lines.
#include <cstdint>
#include <string>

#include "harrier/msg/command.h"
#include "harrier/msg/trajectory.h"
#include "harrier/tracker/tracker.hpp"
#include "tracker_settings.hpp"

namespace harrier::tracker {

/// The command as its message (state stamp and sequence left to the caller).
void ToMsg(const PlantCommand& c, msg::Command* out);

void Log(const ModeChange& change);

/// The trajectory sample received at receive_ns; false with *error when its spline is
/// not valid.
bool FromMsg(const msg::Trajectory& t, int64_t receive_ns, TrajectorySample* out, std::string* error);

/// The law's gains, at start-up.
void LogLaw(const TwoDofController& law);
/// The first command: which planners were ready (when the gate waits for any).
void LogArmed(const Tracker& tracker, int64_t now_ns);
void Log(const CustomizationOutcome& o, const Tracker& tracker);
/// A trajectory whose spline could not be converted.
void LogRefused(const msg::Trajectory& t, const std::string& error, uint64_t refused);
/// What the tracker did, at its end.
void Log(const TrackerStats& st);
/// `allow`: a refusal may be logged now (throttled by the caller).
void Log(const TrajectoryUpdate& u, const msg::Trajectory& t, uint64_t refused, bool allow);

}  // namespace harrier::tracker
