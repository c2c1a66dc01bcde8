#include "harrier/analysis/traces.hpp"

#include <algorithm>
#include <fstream>
#include <limits>
#include <sstream>

#include "harrier/model/angle.hpp"

namespace harrier::analysis {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// A number, NaN for anything else (a trace's field is never trusted to parse).
double Number(const std::string& s) {
  try {
    std::size_t used = 0;
    const double v = std::stod(s, &used);
    return used == s.size() ? v : kNan;
  } catch (const std::exception&) {
    return kNan;
  }
}

// The larger (smaller) of a running extreme and a sample, a non-finite sample the worst:
// a diverged state must not read as no excursion (std::max(x, NaN) is x).
double Worst(double extreme, double sample) {
  return std::isfinite(sample) ? std::max(extreme, sample) : kInf;
}
double Least(double extreme, double sample) {
  return std::isfinite(sample) ? std::min(extreme, sample) : -kInf;
}

// |theta - 90 deg| wrapped into [0, 180] [deg].
double PitchErrorDeg(double theta_rad) {
  return std::abs(model::WrapAngle(theta_rad - model::kPi / 2)) * 180.0 / model::kPi;
}

// Calls `row` with the fields of each line after the header that has at least min_fields.
template <typename Row>
void ForEachLine(const std::string& path, std::size_t min_fields, Row row) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const std::vector<std::string> f = Split(line);
    if (f.size() >= min_fields) row(f);
  }
}

}  // namespace

std::vector<TruthRow> ReadTruth(const std::string& path) {
  std::vector<TruthRow> rows;
  ForEachLine(path, 11, [&rows](const std::vector<std::string>& f) {
    if (f[9] != "1") return;
    TruthRow r;
    r.t_s = Number(f[0]);
    for (int i = 0; i < 6; ++i) r.q[static_cast<std::size_t>(i)] = Number(f[static_cast<std::size_t>(1 + i)]);
    r.f_xb_n = Number(f[7]);
    r.f_zb_n = Number(f[8]);
    r.armed = true;
    if (f.size() >= 14) {
      const double g = Number(f[13]);
      r.guard = g >= 0 && g <= 3 ? static_cast<Guard>(static_cast<int>(g)) : Guard::kUnknown;
    }
    if (std::isfinite(r.t_s)) rows.push_back(r);
  });
  return rows;
}

std::vector<CommandRow> ReadCommands(const std::string& path) {
  std::vector<CommandRow> rows;
  ForEachLine(path, 3, [&rows](const std::vector<std::string>& f) {
    const double t_s = Number(f[0]);
    const double mode = Number(f[1]);
    if (std::isfinite(t_s) && std::isfinite(mode)) rows.push_back({t_s, static_cast<int>(mode), f[2]});
  });
  return rows;
}

std::vector<TrajectoryRow> ReadTrajectories(const std::string& path) {
  std::vector<TrajectoryRow> rows;
  ForEachLine(path, 3, [&rows](const std::vector<std::string>& f) {
    const TrajectoryRow r{Number(f[0]), Number(f[1]), f[2]};
    if (std::isfinite(r.t_s) && !r.source.empty()) rows.push_back(r);
  });
  return rows;
}

std::vector<OwnerChange> OwnerChanges(const std::vector<CommandRow>& commands, double since_s) {
  std::vector<OwnerChange> changes;
  std::string last;
  for (const CommandRow& c : commands) {
    if (c.source.empty()) continue;
    if (!last.empty() && c.source != last && c.t_s >= since_s) {
      changes.push_back({c.t_s, last, c.source});
    }
    last = c.source;
  }
  return changes;
}

std::vector<OwnerSwitch> OwnerSwitches(const std::vector<TrajectoryRow>& trajectories) {
  std::vector<OwnerSwitch> switches;
  const TrajectoryRow* last = nullptr;
  for (const TrajectoryRow& r : trajectories) {
    if (last != nullptr && r.source != last->source) {
      switches.push_back({r.t_s, last->source, r.source, 1e3 * (r.t_s - last->t_s)});
    }
    last = &r;
  }
  return switches;
}

std::vector<ModeExit> ModeExits(const std::vector<CommandRow>& commands, int mode) {
  std::vector<ModeExit> exits;
  bool in_mode = false;
  for (const CommandRow& c : commands) {
    if (in_mode && c.mode != mode) exits.push_back({c.t_s, c.mode});
    in_mode = c.mode == mode;
  }
  return exits;
}

double LiveTime(const std::vector<TruthRow>& truth) {
  return truth.empty() ? kNan : truth.front().t_s;
}

Excursion ExcursionBetween(const std::vector<TruthRow>& truth, double t_from, double t_to) {
  Excursion e;
  for (const TruthRow& r : truth) {
    if (r.t_s < t_from || r.t_s > t_to) continue;
    if (e.samples == 0) {
      e.x0_m = r.q[0];
      e.z0_m = r.q[1];
      e.pitch_at_start_deg = PitchErrorDeg(r.q[2]);
      e.speed_at_start_mps = std::abs(r.q[3]);
      e.z_min_m = e.z_max_m = r.q[1];
    }
    ++e.samples;
    e.max_dx_m = Worst(e.max_dx_m, std::abs(r.q[0] - e.x0_m));
    e.max_dz_m = Worst(e.max_dz_m, std::abs(r.q[1] - e.z0_m));
    e.max_pitch_deg = Worst(e.max_pitch_deg, PitchErrorDeg(r.q[2]));
    e.z_min_m = Least(e.z_min_m, r.q[1]);
    e.z_max_m = Worst(e.z_max_m, r.q[1]);
  }
  return e;
}

double CommandedAgainAfter(const std::vector<TruthRow>& truth, double t_s) {
  for (const TruthRow& r : truth) {
    if (r.t_s >= t_s && r.guard == Guard::kCommand) return r.t_s;
  }
  return kNan;
}

std::array<double, 4> TimeUnderGuard(const std::vector<TruthRow>& truth, double t_from,
                                     double t_to) {
  std::array<double, 4> seconds{};
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const TruthRow& r = truth[i - 1];
    const double a = std::max(r.t_s, t_from);
    const double b = std::min(truth[i].t_s, t_to);
    const int g = static_cast<int>(r.guard);
    if (b > a && g >= 0 && g <= 3) seconds[static_cast<std::size_t>(g)] += b - a;
  }
  return seconds;
}

void HoverJudge::Add(double x_m, double theta_rad, double target_x_m) {
  ++v_.samples;
  const double x_error = std::abs(x_m - target_x_m);
  const double pitch = PitchErrorDeg(theta_rad);
  const double worst = std::numeric_limits<double>::infinity();
  v_.max_x_error_m = std::max(v_.max_x_error_m, std::isfinite(x_error) ? x_error : worst);
  v_.max_theta_error_deg = std::max(v_.max_theta_error_deg, std::isfinite(pitch) ? pitch : worst);
}

HoverVerdict HoverJudge::verdict() const {
  HoverVerdict v = v_;
  v.pass = v.samples > 0 && v.max_x_error_m < max_x_error_m_ &&
           v.max_theta_error_deg < max_theta_error_deg_;
  return v;
}

HoverVerdict HoverCheck(const std::vector<TruthRow>& truth, double t_from, double target_x_m,
                        double max_x_error_m, double max_theta_error_deg) {
  HoverJudge judge(max_x_error_m, max_theta_error_deg);
  for (const TruthRow& r : truth) {
    if (r.t_s >= t_from) judge.Add(r.q[0], r.q[2], target_x_m);
  }
  return judge.verdict();
}

double FinalMeanAbsError(const std::vector<TruthRow>& truth, double target_x_m, double window_s) {
  if (truth.empty()) return kNan;
  const double from = truth.back().t_s - window_s;
  double sum = 0.0;
  int n = 0;
  for (const TruthRow& r : truth) {
    if (r.t_s < from) continue;
    sum += std::abs(r.q[0] - target_x_m);
    ++n;
  }
  return n > 0 ? sum / n : kNan;
}

SwitchResult AnalyseSwitch(const std::vector<CommandRow>& commands, const SwitchSpec& spec) {
  SwitchResult out;
  out.owner_changes = static_cast<int>(OwnerChanges(commands).size());
  out.owner_changes_after_recovery = static_cast<int>(OwnerChanges(commands, spec.recover_s).size());
  const bool both = std::isfinite(spec.both_fail_s);
  bool primary_seen = false;  // the standby owns legitimately until the primary's first plan
  bool primary_back = false;  // the primary took the plan back after recovering
  for (const CommandRow& c : commands) {
    if (c.source == spec.primary) primary_seen = true;
    const bool after_fault = c.t_s >= spec.fault_s;
    if (after_fault && !primary_seen && spec.expects_switch && std::isnan(out.latency_ms)) {
      out.before_primary = true;
    }
    if (!after_fault || !spec.expects_switch) {
      // A healthy primary owns the plan: the standby's samples are spurious switches.
      if (c.source == spec.standby && primary_seen) ++out.non_owner_samples;
      continue;
    }
    const bool failed_primary =
        c.source == spec.primary && (c.t_s < spec.recover_s || !spec.primary_returns);
    if (failed_primary) {
      ++out.non_owner_samples;
      if (c.t_s > spec.fault_s + spec.grace_s) ++out.from_failed_planner;
    }
    if (both) {
      if (c.t_s >= spec.both_fail_s && std::isnan(out.latency_ms) && c.mode == 0) {
        out.latency_ms = 1e3 * (c.t_s - spec.both_fail_s);
      }
      // The standby died too: after its last plan, none of its samples may be flown.
      if (c.source == spec.standby &&
          c.t_s >= spec.both_fail_s + spec.grace_s + spec.last_plan_s) {
        ++out.non_owner_samples;
        ++out.from_failed_planner;
      }
      continue;
    }
    if (c.source == spec.standby && std::isnan(out.latency_ms)) {
      out.latency_ms = 1e3 * (c.t_s - spec.fault_s);
    }
    if (spec.primary_returns && c.source == spec.primary && c.t_s >= spec.recover_s) {
      primary_back = true;
    }
    // Once the primary flies again, the standby's samples are spurious again.
    if (primary_back && c.source == spec.standby) ++out.non_owner_samples;
  }
  out.primary_back = primary_back;
  if (out.before_primary) out.latency_ms = kNan;
  return out;
}

}  // namespace harrier::analysis
