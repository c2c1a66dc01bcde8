#pragma once
// Symmetric message <-> library struct conversions (as OCS2's
// RosMsgConversions.h). Libraries never see wire or configuration types.
#include "harrier/model/ducted_fan.hpp"
#include "harrier/model/types.hpp"
#include "harrier/msg/command.h"
#include "harrier/msg/measurement.h"
#include "harrier/msg/mission.h"
#include "harrier/msg/state.h"

namespace harrier::services {

void ToMsg(const model::PositionVector& z, msg::Measurement* out);
model::PositionVector FromMsg(const msg::Measurement& in);

void ToMsg(const model::InputVector& u, msg::Command* out);
model::InputVector FromMsg(const msg::Command& in);

void ToMsg(const model::StateVector& x, const model::StateMatrix& covariance,
           msg::StateEstimate* out);
model::StateVector FromMsg(const msg::StateEstimate& in);
model::StateMatrix CovarianceFromMsg(const msg::StateEstimate& in);

/// "hover", "trajectory" or "watchdog" (logs and progress lines).
const char* ToString(msg::ControlMode mode);

/// Nanoseconds of the system clock <-> seconds (double keeps ~0.2 us at 1.7e9 s; the
/// libraries run on seconds relative to a process epoch to keep full precision).
inline double NsToS(int64_t ns, int64_t epoch_ns) { return 1e-9 * static_cast<double>(ns - epoch_ns); }
inline int64_t SToNs(double s, int64_t epoch_ns) { return epoch_ns + static_cast<int64_t>(s * 1e9); }

}  // namespace harrier::services
