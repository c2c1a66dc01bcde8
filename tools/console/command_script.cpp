#include "command_script.hpp"

#include <cmath>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace harrier::console {
namespace {

// Values each `set` field takes.
const std::map<std::string, std::size_t>& Fields() {
  static const std::map<std::string, std::size_t> kFields = {
      {"q_diag", 6},  {"r_diag", 2},        {"clf_gamma", 1},  {"horizon_s", 1},
      {"mass_kg", 1}, {"inertia_kg_m2", 1}, {"mg_eff_n", 1},   {"fxb_bounds", 2},
      {"fzb_bounds", 2}, {"z_floor_m", 1},  {"z_ceiling_m", 1}};
  return kFields;
}

// A decimal number as an operator writes one ("2.5", "-1e-3"), or nan / inf spelled out
// (which the planners then refuse with their reason); not hex ("0x10" is not 16) and
// nothing after it. std::stod alone takes both.
bool ParseNumber(const std::string& word, double* v) {
  static const std::regex kDecimal(R"([+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?)");
  static const std::regex kSpelled(R"([+-]?(nan|inf|infinity))", std::regex::icase);
  if (!std::regex_match(word, kDecimal) && !std::regex_match(word, kSpelled)) return false;
  try {
    *v = std::stod(word);
  } catch (const std::out_of_range&) {
    return false;  // beyond a double
  }
  return true;
}

bool ReadNumbers(std::istringstream& in, std::vector<double>* out, std::string* error) {
  std::string word;
  while (in >> word) {
    double v = 0.0;
    if (!ParseNumber(word, &v)) {
      *error = "'" + word + "' is not a number";
      return false;
    }
    out->push_back(v);
  }
  return true;
}

std::string Trimmed(const std::string& line) {
  const std::string s = line.substr(0, line.find('#'));
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

}  // namespace

std::optional<Command> ParseCommand(const std::string& line, std::string* error) {
  error->clear();
  const std::string text = Trimmed(line);
  if (text.empty()) return std::nullopt;
  std::istringstream in(text);
  std::string verb;
  in >> verb;
  Command c;
  c.text = text;
  std::size_t want = 0;
  if (verb == "target") {
    c.kind = Command::Kind::kTarget;
    want = 2;
  } else if (verb == "forward") {
    c.kind = Command::Kind::kForward;
    want = 2;
  } else if (verb == "circle") {
    c.kind = Command::Kind::kCircle;
    want = 3;
  } else if (verb == "box") {
    c.kind = Command::Kind::kBox;
    want = 4;
  } else if (verb == "set" || verb == "clear") {
    c.kind = verb == "set" ? Command::Kind::kSet : Command::Kind::kClear;
    if (!(in >> c.field)) {
      *error = verb + ": which field?";
      return std::nullopt;
    }
    const bool known = Fields().count(c.field) > 0;
    if (c.kind == Command::Kind::kClear && (known || c.field == "regions" || c.field == "all")) {
      std::string extra;
      if (in >> extra) {
        *error = "clear " + c.field + ": unexpected '" + extra + "'";
        return std::nullopt;
      }
      return c;
    }
    if (!known) {
      *error = "unknown field '" + c.field + "'";
      return std::nullopt;
    }
    want = Fields().at(c.field);
  } else {
    *error = "unknown command '" + verb + "' (target, forward, set, circle, box, clear)";
    return std::nullopt;
  }
  if (!ReadNumbers(in, &c.values, error)) return std::nullopt;
  if (c.values.size() != want) {
    *error = verb + (c.field.empty() ? "" : " " + c.field) + ": " + std::to_string(c.values.size()) +
             " values, expected " + std::to_string(want);
    return std::nullopt;
  }
  return c;
}

std::vector<Command> ParseProfile(const std::string& text, const std::string& path) {
  std::vector<Command> out;
  std::istringstream in(text);
  std::string line;
  double last_s = 0.0;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string body = Trimmed(line);
    if (body.empty()) continue;
    const auto where = [&](const std::string& why) {
      return std::invalid_argument(path + ":" + std::to_string(number) + ": " + why);
    };
    std::istringstream words(body);
    std::string time_word;
    words >> time_word;
    double at_s = NAN;
    if (!ParseNumber(time_word, &at_s) || !std::isfinite(at_s) || at_s < 0.0) {
      throw where("'" + time_word + "' is not a time [s] >= 0");
    }
    if (at_s < last_s) throw where("time " + time_word + " s is before the previous line's");
    last_s = at_s;
    std::string rest;
    std::getline(words, rest);
    std::string error;
    std::optional<Command> c = ParseCommand(rest, &error);
    if (!c) throw where(error.empty() ? "a time without a command" : error);
    c->at_s = at_s;
    out.push_back(std::move(*c));
  }
  return out;
}

bool Apply(const Command& c, ConsoleState* state) {
  model::Customization& m = state->customization;
  const std::vector<double>& v = c.values;
  switch (c.kind) {
    case Command::Kind::kTarget:
      state->target_x_m = v[0];
      state->target_z_m = v[1];
      state->target_set = true;
      state->forward_flight = false;
      return false;
    case Command::Kind::kForward:
      state->forward_flight = true;
      state->forward_velocity_mps = v[0];
      state->forward_z_m = v[1];
      return false;
    case Command::Kind::kCircle:
      m.circles.push_back({v[0], v[1], v[2]});
      break;
    case Command::Kind::kBox:
      m.boxes.push_back({v[0], v[1], v[2], v[3]});
      break;
    case Command::Kind::kSet:
    case Command::Kind::kClear: {
      const bool set = c.kind == Command::Kind::kSet;
      const std::string& f = c.field;
      if (f == "all") {
        const uint32_t version = m.version;
        m = model::Customization{};
        m.version = version;
      } else if (f == "regions") {
        m.circles.clear();
        m.boxes.clear();
        m.z_floor_m.reset();
        m.z_ceiling_m.reset();
      } else if (f == "q_diag") {
        m.q_diag.reset();
        if (set) m.q_diag = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(v.data());
      } else if (f == "r_diag") {
        m.r_diag.reset();
        if (set) m.r_diag = Eigen::Vector2d(v[0], v[1]);
      } else if (f == "fxb_bounds" || f == "fzb_bounds") {
        auto& b = f == "fxb_bounds" ? m.fxb_bounds : m.fzb_bounds;
        b.reset();
        if (set) b = model::InputBounds{v[0], v[1]};
      } else {
        std::optional<double>* scalar = f == "clf_gamma"       ? &m.clf_gamma
                                        : f == "horizon_s"     ? &m.horizon_s
                                        : f == "mass_kg"       ? &m.mass_kg
                                        : f == "inertia_kg_m2" ? &m.inertia_kg_m2
                                        : f == "mg_eff_n"      ? &m.mg_eff_n
                                        : f == "z_floor_m"     ? &m.z_floor_m
                                                               : &m.z_ceiling_m;
        scalar->reset();
        if (set) *scalar = v[0];
      }
      break;
    }
  }
  ++m.version;
  return true;
}

}  // namespace harrier::console
