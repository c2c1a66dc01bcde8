#pragma once
// The planner node's edges: the DDS samples as the core's types and back, and the core's
// outcomes as log lines (the system tests read some of them).
#include <cstdint>
#include <string>

#include "harrier/msg/mission.h"
#include "harrier/msg/planner_status.h"
#include "harrier/planner/planner_core.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "planner_settings.hpp"

namespace harrier::planner {

/// The mission's request; the reason when it cannot be flown (CheckMission: a target outside
/// the arena, forward flight with regions in force, a forward flight command the start-up
/// forward problem refuses), else "".
std::string MissionFromMsg(const msg::Mission& m, const PlannerCoreConfig& core,
                           const model::Customization* in_force, MissionInput* out);
msg::SolveStatus ToMsgStatus(ntg::NtgStatus status);

void LogSettings(const NodeSettings& settings);
void LogMission(uint32_t mission_id, const MissionInput& mission);
void LogApplied(const PlannerCustomizationOutcome& o, const PlannerCore& core);
/// The mode's events: the hold target, entering and leaving forward flight, and (throttled)
/// a mission not flown as asked.
void LogMode(const CoreStep& step, int64_t now_ns, services::LogThrottle* refusals);
/// A solve's events: forward flight plans and given-up commands, failures (throttled), the
/// end of the warm-up, a version found unflyable.
void LogStep(const CoreStep& step, const PlannerCore& core, int64_t now_ns, services::LogThrottle* failures);

struct NodeTotals {
  const services::SampleStats& solve_ms;
  const services::SampleStats& prepare_ms;
  const services::SampleStats& overhead_ms;
  uint64_t keepalive_republished = 0;
  uint64_t status_published = 0;
  uint64_t estimates = 0;
};
void LogStopping(const PlannerCore& core, const NodeTotals& totals);

}  // namespace harrier::planner
