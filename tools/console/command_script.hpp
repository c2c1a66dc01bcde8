#pragma once
// The operator's commands (harrier_console), one per line, typed or in a profile file:
//
//   target X Z                  hover at (X, Z) [m] (z down): the receding-horizon mode
//   forward V Z                 forward flight at V [m/s] and altitude Z [m] (paper sec. 5.2:
//                               the operator's sticks); `target` returns to hover
//   set FIELD V...              an override: q_diag (6), r_diag (2), clf_gamma, horizon_s,
//                               mass_kg, inertia_kg_m2, mg_eff_n, fxb_bounds (min max),
//                               fzb_bounds (min max), z_floor_m, z_ceiling_m
//   circle X Z R                a keep-out circle [m]
//   box XMIN XMAX ZMIN ZMAX     a keep-out box [m]
//   clear FIELD|regions|all     drop an override, every region, or everything
//
// In a profile each line starts with the time [s] after the start at which it is sent;
// '#' starts a comment. Every change except `target` and `forward` makes a new customization version
// (model/customization.hpp): the whole set of overrides in force, so a planner that
// restarts gets it from the newest sample.
#include <optional>
#include <string>
#include <vector>

#include "harrier/model/customization.hpp"

namespace harrier::console {

struct Command {
  enum class Kind { kTarget, kForward, kSet, kCircle, kBox, kClear };
  Kind kind = Kind::kTarget;
  std::string field;           // kSet, kClear
  std::vector<double> values;  // kTarget (x, z), kForward (v, z), kSet, kCircle, kBox
  double at_s = 0.0;           // profile lines only
  std::string text;            // the line as written, for reports
};

/// Parses one command line (no time). nullopt with `error` ("unknown field 'mas'") when it
/// is not a command; an empty or comment line gives nullopt with an empty error.
std::optional<Command> ParseCommand(const std::string& line, std::string* error);

/// A profile: every non-empty line "AT_S COMMAND", times non-decreasing. Throws
/// std::invalid_argument("PATH:LINE: reason") on the first bad line.
std::vector<Command> ParseProfile(const std::string& text, const std::string& path);

/// The state the console keeps: the overrides in force and the mission (hover target or
/// forward flight command).
struct ConsoleState {
  model::Customization customization;  // version 0 until the first change
  double target_x_m = 0.0;
  double target_z_m = 0.0;
  bool target_set = false;
  bool forward_flight = false;
  double forward_velocity_mps = 0.0;
  double forward_z_m = 0.0;
};

/// Applies `c`; a change of the customization increments its version. True when the
/// customization changed (it is to be published), false for a mission (target, forward).
bool Apply(const Command& c, ConsoleState* state);

}  // namespace harrier::console
