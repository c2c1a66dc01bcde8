// harrier_console: the operator's station. Sends hover targets (mission topic) and online
// customizations (customization topic: mission, condition, environment; command_script.hpp)
// from a profile of timed commands (--config PROFILE) or typed at the terminal, and reports
// for every version which planner applied it and how long after it was sent, or which
// refused it and why (their status topic). In a launch file it is one more process: after
// its profile it keeps reporting until it is stopped.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "command_script.hpp"
#include "harrier/config/json_file.hpp"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/missionPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"

namespace harrier::console {
namespace {

namespace topics = services::topics;
using services::NowNs;

struct Options {
  uint32_t vehicle_id = 0;
  bool exit_after_profile = false;
  std::string summary_json;
};

// What each planner said of one version.
struct Answer {
  bool refused = false;
  double after_ms = 0.0;  // from publication to the first status that said so
  std::string reason;
  // Applied, but the planner found no plan under it (planner_status.idl).
  bool unflyable = false;
  std::string unflyable_reason;
};

struct Version {
  std::string command;
  int64_t published_ns = 0;
  std::map<std::string, Answer> answers;  // by planner id
  model::Customization content;
};

class Console {
 public:
  Console(const services::NodeOptions& node, const Options& options)
      : options_(options),
        participant_(services::MakeParticipantOptions(node)),
        customization_writer_(participant_, topics::kCustomization, topics::kCustomizationWriter),
        mission_writer_(participant_, topics::kMission, topics::kMissionWriter),
        status_reader_(participant_, topics::kPlannerStatus, topics::kPlannerStatusReader,
                       StatusCallbacks()),
        customization_reader_(participant_, topics::kCustomization, topics::kCustomizationReader,
                              CustomizationCallbacks()),
        in_force_reader_(participant_, topics::kCustomizationInForce,
                         topics::kCustomizationInForceReader, CustomizationCallbacks()),
        mission_reader_(participant_, topics::kMission, topics::kMissionReader, MissionCallbacks()) {}

  // Applies and sends one command; false when it could not be sent.
  bool Send(const Command& c) {
    const bool mission = c.kind == Command::Kind::kTarget || c.kind == Command::Kind::kForward;
    mission ? CatchUpMission() : CatchUp();
    if (!Apply(c, &state_)) {
      msg::Mission m;
      m.vehicle_id(options_.vehicle_id);
      {
        // Mission ids only increase for the vehicle: above every one seen (the launcher's, another
        // console's), so that each planner's answer names this one.
        std::lock_guard<std::mutex> lock(mutex_);
        mission_id_ = std::max(mission_id_, highest_mission_seen_) + 1;
        missions_[mission_id_] = Version{c.text, NowNs(), {}, {}};
        mission_states_[mission_id_] = state_;
      }
      m.mission_id(mission_id_);
      m.target_x_m(state_.target_x_m);
      m.target_z_m(state_.target_z_m);
      m.mode(state_.forward_flight ? msg::MISSION_MODE_FORWARD_FLIGHT : msg::MISSION_MODE_HOVER);
      m.forward_velocity_mps(state_.forward_velocity_mps);
      m.forward_z_m(state_.forward_z_m);
      mission_writer_.Publish(m);
      if (state_.forward_flight) {
        spdlog::info("mission {}: forward flight at {:.2f} m/s, z {:.3f} m", mission_id_,
                     state_.forward_velocity_mps, state_.forward_z_m);
      } else {
        spdlog::info("mission {}: hover target ({:.3f}, {:.3f}) m", mission_id_, state_.target_x_m,
                     state_.target_z_m);
      }
      return true;
    }
    msg::Customization m;
    std::string error;
    if (!services::ToMsg(state_.customization, &m, &error)) {
      spdlog::error("'{}' not sent: {}", c.text, error);
      return false;
    }
    m.vehicle_id(options_.vehicle_id);
    const uint32_t v = state_.customization.version;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      versions_[v] = Version{c.text, NowNs(), {}, state_.customization};
    }
    customization_writer_.Publish(m);
    spdlog::info("customization {} sent: {}", v, c.text);
    return true;
  }

  // Prints the answers that arrived since the last call.
  void Report() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, answer] : fresh_missions_) {
      const auto& [planner, a] = answer;
      if (a.refused) {
        spdlog::warn("mission {} REFUSED by {} after {:.1f} ms: {}", id, planner, a.after_ms, a.reason);
      } else {
        spdlog::info("mission {} in force at {} after {:.1f} ms", id, planner, a.after_ms);
      }
    }
    fresh_missions_.clear();
    for (const auto& [v, answer] : fresh_) {
      const auto& [planner, a] = answer;
      if (a.refused) {
        spdlog::warn("customization {} REFUSED by {} after {:.1f} ms: {}", v, planner, a.after_ms,
                     a.reason);
      } else {
        spdlog::info("customization {} applied by {} after {:.1f} ms", v, planner, a.after_ms);
      }
    }
    fresh_.clear();
  }

  void WriteSummary() const {
    if (options_.summary_json.empty()) return;
    std::lock_guard<std::mutex> lock(mutex_);
    config::Json j = config::Json::array();
    for (const auto& [v, version] : versions_) {
      config::Json e;
      e["version"] = v;
      e["command"] = version.command;
      e["published_ns"] = version.published_ns;  // system clock
      e["answers"] = config::Json::object();
      for (const auto& [planner, a] : version.answers) {
        e["answers"][planner] = {{"refused", a.refused}, {"after_ms", a.after_ms}, {"reason", a.reason},
                                 {"unflyable", a.unflyable}, {"unflyable_reason", a.unflyable_reason}};
      }
      j.push_back(e);
    }
    config::Json missions = config::Json::array();
    for (const auto& [id, mission] : missions_) {
      config::Json e{{"mission_id", id}, {"command", mission.command}, {"published_ns", mission.published_ns}};
      e["answers"] = config::Json::object();
      for (const auto& [planner, a] : mission.answers) {
        e["answers"][planner] = {{"refused", a.refused}, {"after_ms", a.after_ms}, {"reason", a.reason}};
      }
      missions.push_back(e);
    }
    config::WriteJsonFile(options_.summary_json, config::Json{{"versions", j}, {"missions", missions}});
  }

 private:
  services::ReaderCallbacks<msg::PlannerStatus> StatusCallbacks() {
    services::ReaderCallbacks<msg::PlannerStatus> cb;
    cb.on_sample = [this](const msg::PlannerStatus& s, const services::ReceivedInfo& info) {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::string planner = s.planner_id().to_string();
      if (s.vehicle_id() != options_.vehicle_id) return;
      in_force_[planner] = s.customization_version();
      highest_mission_seen_ = std::max({highest_mission_seen_, s.mission_id(), s.refused_mission_id()});
      mission_in_force_[planner] = s.mission_id();
      NoteMission(s.mission_id(), planner, false, "", info.receive_ns);
      if (s.refused_mission_id() != 0) {
        NoteMission(s.refused_mission_id(), planner, true, s.refused_mission_reason().to_string(),
                    info.receive_ns);
      }
      highest_seen_ = std::max({highest_seen_, s.customization_version(), s.refused_version()});
      Note(s.customization_version(), planner, false, "", info.receive_ns);
      if (s.refused_version() != 0) {
        Note(s.refused_version(), planner, true, s.refused_reason().to_string(), info.receive_ns);
      }
      const auto it = versions_.find(s.unflyable_version());
      if (s.unflyable_version() != 0 && it != versions_.end()) {
        Answer& a = it->second.answers[planner];
        if (!a.unflyable) {
          a.unflyable = true;
          a.unflyable_reason = s.unflyable_reason().to_string();
          spdlog::warn("customization {} in force, but {} finds no plan under it: {}",
                       s.unflyable_version(), planner, a.unflyable_reason);
        }
      }
    };
    return cb;
  }

  // The vehicle's versions, not only this console's: a change builds on the version the
  // planners have in force, numbered above every version any planner has answered or the
  // topic holds (versions only increase), and never on an override the planners refused.
  // A console (re)started mid-flight so keeps what is in force.
  void CatchUp() {
    std::lock_guard<std::mutex> lock(mutex_);
    const uint32_t ours = state_.customization.version;
    const auto sent = versions_.find(ours);
    bool refused = false, applied = false;
    if (sent != versions_.end()) {
      for (const auto& [planner, a] : sent->second.answers) (a.refused ? refused : applied) = true;
    }
    uint32_t in_force = 0;
    for (const auto& [planner, v] : in_force_) in_force = std::max(in_force, v);
    // Our last version stands while unanswered or applied and nothing newer is in force; a
    // fresh console, one whose last version was refused, or one that another console's
    // newer version overtook, starts from what is in force.
    if (sent == versions_.end() || (refused && !applied) || in_force > ours) {
      const model::Customization* content = nullptr;
      if (const auto it = versions_.find(in_force); it != versions_.end()) content = &it->second.content;
      if (const auto it = on_topic_.find(in_force); it != on_topic_.end()) content = &it->second;
      if (content != nullptr) {
        if (content->version != ours) spdlog::info("building on customization {}, in force", in_force);
        state_.customization = *content;
      } else if (in_force != 0) {
        spdlog::warn("customization {} is in force but its content is not on the topic: this "
                     "change starts from the configured values", in_force);
        state_.customization = model::Customization{};
      } else if (refused) {
        state_.customization = model::Customization{};  // nothing in force: the configured values
      }
    }
    state_.customization.version = std::max(highest_seen_, ours);
  }

  // A console's first mission starts from the mission on the topic (the launcher's or another
  // console's), and a refused mission does not stay in its state: the next starts from the
  // newest one this console sent that no planner refused (or from the topic's).
  void CatchUpMission() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (missions_.empty()) {
      if (const ConsoleState* in_force = TopicMissionInForce()) RestoreMission(*in_force);
      return;
    }
    const auto sent = missions_.find(mission_id_);
    if (sent == missions_.end()) return;
    bool refused = false, applied = false;
    for (const auto& [planner, a] : sent->second.answers) (a.refused ? refused : applied) = true;
    if (!refused || applied) return;
    const ConsoleState* topic = TopicMissionInForce();
    ConsoleState keep = topic != nullptr ? *topic : ConsoleState{};
    for (auto it = missions_.rbegin(); it != missions_.rend(); ++it) {
      bool bad = false;
      for (const auto& [planner, a] : it->second.answers) bad = bad || a.refused;
      if (!bad && it->first != mission_id_) {
        keep = mission_states_[it->first];
        break;
      }
    }
    spdlog::info("mission {} was refused: the next one starts from ({:.3f}, {:.3f}) m{}", mission_id_,
                 keep.target_x_m, keep.target_z_m, keep.forward_flight ? ", forward flight" : "");
    RestoreMission(keep);
  }

  // The mission on the topic that the planners have in force (the newest they report), or
  // nullptr.
  const ConsoleState* TopicMissionInForce() const {
    uint32_t in_force = 0;
    for (const auto& [planner, id] : mission_in_force_) in_force = std::max(in_force, id);
    const auto it = topic_missions_.find(in_force);
    return it == topic_missions_.end() ? nullptr : &it->second;
  }

  void RestoreMission(const ConsoleState& from) {
    state_.target_x_m = from.target_x_m;
    state_.target_z_m = from.target_z_m;
    state_.target_set = from.target_set;
    state_.forward_flight = from.forward_flight;
    state_.forward_velocity_mps = from.forward_velocity_mps;
    state_.forward_z_m = from.forward_z_m;
  }

  services::ReaderCallbacks<msg::Mission> MissionCallbacks() {
    services::ReaderCallbacks<msg::Mission> cb;
    cb.on_sample = [this](const msg::Mission& m, const services::ReceivedInfo&) {
      if (m.vehicle_id() != options_.vehicle_id) return;
      std::lock_guard<std::mutex> lock(mutex_);
      highest_mission_seen_ = std::max(highest_mission_seen_, m.mission_id());
      if (missions_.count(m.mission_id()) > 0) return;  // this console's own
      ConsoleState s;
      s.target_x_m = m.target_x_m();
      s.target_z_m = m.target_z_m();
      s.target_set = true;
      s.forward_flight = m.mode() == msg::MISSION_MODE_FORWARD_FLIGHT;
      s.forward_velocity_mps = m.forward_velocity_mps();
      s.forward_z_m = m.forward_z_m();
      topic_missions_[m.mission_id()] = s;
      while (topic_missions_.size() > 8) topic_missions_.erase(topic_missions_.begin());
    };
    return cb;
  }

  void NoteMission(uint32_t id, const std::string& planner, bool refused, const std::string& reason,
                   int64_t receive_ns) {
    NoteAnswer(id, planner, refused, reason, receive_ns, &missions_, &fresh_missions_);
  }

  services::ReaderCallbacks<msg::Customization> CustomizationCallbacks() {
    services::ReaderCallbacks<msg::Customization> cb;
    cb.on_sample = [this](const msg::Customization& m, const services::ReceivedInfo&) {
      if (m.vehicle_id() != options_.vehicle_id) return;
      model::Customization c;
      std::string error;
      std::lock_guard<std::mutex> lock(mutex_);
      highest_seen_ = std::max(highest_seen_, m.version());
      if (services::FromMsg(m, &c, &error)) {
        on_topic_[m.version()] = std::move(c);
        while (on_topic_.size() > model::VersionFollower::kHeld) on_topic_.erase(on_topic_.begin());
      }
    };
    return cb;
  }

  void Note(uint32_t v, const std::string& planner, bool refused, const std::string& reason,
            int64_t receive_ns) {
    NoteAnswer(v, planner, refused, reason, receive_ns, &versions_, &fresh_);
  }

  // The first answer of `planner` to version (or mission) `id` of `sent`, also queued in
  // `fresh` for Report(); what this console did not send is not followed.
  static void NoteAnswer(uint32_t id, const std::string& planner, bool refused, const std::string& reason,
                         int64_t receive_ns, std::map<uint32_t, Version>* sent,
                         std::vector<std::pair<uint32_t, std::pair<std::string, Answer>>>* fresh) {
    const auto it = sent->find(id);
    if (it == sent->end() || it->second.answers.count(planner) > 0) return;
    Answer a;
    a.refused = refused;
    a.after_ms = 1e-6 * static_cast<double>(receive_ns - it->second.published_ns);
    a.reason = reason;
    it->second.answers[planner] = a;
    fresh->push_back({id, {planner, a}});
  }

  const Options options_;
  ConsoleState state_;
  uint32_t mission_id_ = 0;
  services::Participant participant_;
  services::Writer<msg::CustomizationPubSubType> customization_writer_;
  services::Writer<msg::MissionPubSubType> mission_writer_;
  mutable std::mutex mutex_;  // versions_, fresh_ (the status listener writes them)
  std::map<uint32_t, Version> versions_;
  std::vector<std::pair<uint32_t, std::pair<std::string, Answer>>> fresh_;
  std::map<std::string, uint32_t> in_force_;        // by planner, from its status
  uint32_t highest_seen_ = 0;                       // any version answered or on the topic
  std::map<uint32_t, model::Customization> on_topic_;  // the topic's newest versions
  // Missions this console sent, with each planner's answer and the state each left behind.
  std::map<uint32_t, Version> missions_;
  std::map<uint32_t, ConsoleState> mission_states_;
  std::vector<std::pair<uint32_t, std::pair<std::string, Answer>>> fresh_missions_;
  uint32_t highest_mission_seen_ = 0;  // on the mission topic or in a planner's answer
  std::map<uint32_t, ConsoleState> topic_missions_;  // the newest missions not sent here
  std::map<std::string, uint32_t> mission_in_force_;  // by planner, from its status
  services::Reader<msg::PlannerStatusPubSubType> status_reader_;
  services::Reader<msg::CustomizationPubSubType> customization_reader_;
  // The planners' versions in force with their content (the console that sent them may be
  // gone).
  services::Reader<msg::CustomizationPubSubType> in_force_reader_;
  services::Reader<msg::MissionPubSubType> mission_reader_;
};

// Typed commands, one per line, from a thread (getline blocks).
class TerminalInput {
 public:
  TerminalInput() : thread_([this] { Read(); }) { thread_.detach(); }
  std::vector<std::string> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(lines_, {});
  }
  bool closed() const { return closed_.load(); }

 private:
  void Read() {
    std::string line;
    while (std::getline(std::cin, line)) {
      std::lock_guard<std::mutex> lock(mutex_);
      lines_.push_back(line);
    }
    closed_.store(true);
  }
  std::mutex mutex_;
  std::vector<std::string> lines_;
  std::atomic<bool> closed_{false};
  std::thread thread_;
};

int Run(const services::NodeOptions& node, const Options& options) {
  if (!node.config_overrides.empty()) {
    spdlog::error("--set '{}': the console has no configuration to change (its --config is a profile)",
                  node.config_overrides.front());
    return services::kExitBadConfig;
  }
  std::vector<Command> profile;
  if (!node.config_path.empty()) {
    std::ifstream in(node.config_path);
    if (!in) {
      spdlog::error("cannot read the profile '{}'", node.config_path);
      return services::kExitBadConfig;
    }
    std::stringstream text;
    text << in.rdbuf();
    try {
      profile = ParseProfile(text.str(), node.config_path);
    } catch (const std::invalid_argument& e) {
      spdlog::error("{}", e.what());
      return services::kExitBadConfig;
    }
  }
  Console console(node, options);
  const auto start = std::chrono::steady_clock::now();
  std::size_t next = 0;
  std::optional<TerminalInput> terminal;
  if (profile.empty()) {
    terminal.emplace();
    std::printf("commands: target X Z | forward V Z | set FIELD V... | circle X Z R | "
                "box X0 X1 Z0 Z1 | clear FIELD|regions|all\n");
  }
  while (!services::WaitForShutdown(std::chrono::milliseconds(5))) {
    const double now_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    while (next < profile.size() && profile[next].at_s <= now_s) console.Send(profile[next++]);
    if (terminal) {
      for (const std::string& line : terminal->Take()) {
        std::string error;
        const std::optional<Command> c = ParseCommand(line, &error);
        if (c) {
          console.Send(*c);
        } else if (!error.empty()) {
          spdlog::warn("not a command: {}", error);
        }
      }
      if (terminal->closed()) break;
    }
    console.Report();
    if (options.exit_after_profile && next == profile.size() && !profile.empty() &&
        now_s > profile.back().at_s + 2.0) {
      break;
    }
  }
  console.Report();
  console.WriteSummary();
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::console

int main(int argc, char** argv) {
  static harrier::console::Options options;
  return harrier::services::RunNode(
      "console", argc, argv, /*config_required=*/false,
      [](CLI::App& app) {
        app.add_option("--vehicle", options.vehicle_id, "vehicle id of the commands");
        app.add_flag("--exit-after-profile", options.exit_after_profile,
                     "exit 2 s after the profile's last command (else: run until stopped)");
        app.add_option("--summary-json", options.summary_json,
                       "on exit: every version sent and each planner's answer");
      },
      [](const harrier::services::NodeOptions& node) { return harrier::console::Run(node, options); });
}
