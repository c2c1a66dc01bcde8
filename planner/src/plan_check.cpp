#include "harrier/planner/plan_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "harrier/model/ducted_fan_trajectory.hpp"

namespace harrier::planner {
namespace {

template <typename... Args>
std::string Format(const char* fmt, Args... args) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), fmt, args...);
  return buf;
}

double Excess(double v, double lo, double hi) { return std::max({lo - v, v - hi, 0.0}); }

}  // namespace

PlanCheck CheckPlan(const HoverMpcConfig& config, const model::SplineTrajectory& trajectory,
                    const PlanCheckOptions& options) {
  PlanCheck out;
  out.min_clearance_m = std::numeric_limits<double>::infinity();
  const model::Customization env = EnvironmentOf(config);
  const int n = std::max(options.samples, 2);
  double worst_input_t = 0.0, worst_clearance_t = 0.0;
  int worst_input = 0;
  for (int k = 0; k < n; ++k) {
    const double t = trajectory.horizon_s * k / (n - 1);
    const model::DesiredPoint d = model::EvaluateDuctedFanTrajectory(config.params, trajectory, t);
    if (!d.state.allFinite() || !d.input.allFinite()) {
      out.ok = false;
      out.reason = Format("the plan is not finite at t = %.3f s", t);
      return out;
    }
    const double ex = Excess(d.input(0), config.fxb_min_n, config.fxb_max_n);
    const double ez = Excess(d.input(1), config.fzb_min_n, config.fzb_max_n);
    if (std::max(ex, ez) > out.worst_input_excess_n) {
      out.worst_input_excess_n = std::max(ex, ez);
      worst_input = ex >= ez ? 0 : 1;
      worst_input_t = t;
    }
    const double clearance = model::RegionClearance(env, d.state(model::kX), d.state(model::kZ));
    if (clearance < out.min_clearance_m) {
      out.min_clearance_m = clearance;
      worst_clearance_t = t;
    }
  }
  if (out.min_clearance_m < -options.region_tolerance_m) {
    out.ok = false;
    out.reason = Format("the plan enters a keep-out region or crosses the floor or ceiling "
                        "(%.3f m deep) at t = %.3f s",
                        -out.min_clearance_m, worst_clearance_t);
  } else if (out.worst_input_excess_n > options.input_tolerance_n) {
    out.ok = false;
    out.reason = Format("%s leaves its bounds by %.3f N at t = %.3f s",
                        worst_input == 0 ? "F_Xb" : "F_Zb", out.worst_input_excess_n, worst_input_t);
  }
  return out;
}

}  // namespace harrier::planner
