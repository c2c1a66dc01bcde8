// io_bridge: the plant interface process. Backend "sim": the ducted
// fan of paper eq. (20) integrated in real time; publishes encoder-like measurements and
// ground truth and applies commands as they arrive. It is the last line of defence
// (plant_loop.hpp): when commands stop for longer than command_timeout_s, or the tracker
// releases control, a hover hold on its own measurements (hover_hold.hpp) keeps the
// vehicle upright where it was; the open-loop safe command only when that estimate is gone.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <mutex>
#include <thread>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/io_bridge/plant_loop.hpp"
#include "harrier/io_bridge/simulator.hpp"
#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/services/conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/latency.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"
#include "io_bridge_config.pb.h"

namespace harrier::io_bridge {
namespace {

using services::NowNs;
namespace topics = services::topics;
namespace fdds = eprosima::fastdds::dds;

struct BridgeSettings {
  SimConfig sim;
  double measurement_rate_hz = 200.0;
  double truth_rate_hz = 100.0;
  CommandGateConfig gate;
  int min_readers = 0;
};

BridgeSettings FromConfig(const config::IoBridge& c, const std::string& path) {
  if (c.has_backend() && c.backend() != "sim") {
    throw config::ConfigError("invalid configuration:\n" + path + ": field 'backend' = '" +
                                c.backend() + "': only \"sim\" is built in");
  }
  BridgeSettings s;
  const config::SimBackend& b = c.sim();
  s.sim.fan = config::FromConfig(b.fan());
  if (b.has_integration_rate_hz()) s.sim.integration_rate_hz = b.integration_rate_hz();
  s.sim.u_min = config::VectorOr<2>(b.u_min_n(), s.sim.u_min);
  s.sim.u_max = config::VectorOr<2>(b.u_max_n(), s.sim.u_max);
  if (b.has_actuator_tau_s()) s.sim.actuator_tau_s = b.actuator_tau_s();
  if (b.has_position_noise_sigma_m()) s.sim.position_noise_sigma_m = b.position_noise_sigma_m();
  if (b.has_theta_noise_sigma_rad()) s.sim.theta_noise_sigma_rad = b.theta_noise_sigma_rad();
  if (b.has_position_quantum_m()) s.sim.position_quantum_m = b.position_quantum_m();
  if (b.has_theta_quantum_rad()) s.sim.theta_quantum_rad = b.theta_quantum_rad();
  if (b.has_seed()) s.sim.seed = b.seed();
  s.sim.initial_state = config::VectorOr<6>(b.initial_state(), s.sim.initial_state);
  s.sim.disturbance = config::VectorOr<3>(b.disturbance(), s.sim.disturbance);
  if (b.has_z_min_m()) s.sim.z_min_m = b.z_min_m();
  if (b.has_z_max_m()) s.sim.z_max_m = b.z_max_m();
  if (b.has_payload_at_s()) s.sim.payload_at_s = b.payload_at_s();
  if (b.has_payload_fraction()) s.sim.payload_fraction = b.payload_fraction();
  if (c.has_measurement_rate_hz()) s.measurement_rate_hz = c.measurement_rate_hz();
  if (c.has_truth_rate_hz()) s.truth_rate_hz = c.truth_rate_hz();
  if (c.has_command_timeout_s()) s.gate.command_timeout_s = c.command_timeout_s();
  s.gate.safe_command = config::VectorOr<2>(
      c.safe_command_n(), model::InputVector(s.sim.fan.mg_eff_n, 0.0));
  if (c.has_hold_until_first_command()) s.gate.hold_until_first_command = c.hold_until_first_command();
  const config::HoverHold& h = c.hover_hold();
  if (!h.has_enabled() || h.enabled()) {
    HoverHoldConfig hold;
    hold.fan = s.sim.fan;
    hold.q_diag = config::VectorOr<6>(h.q_diag(), hold.q_diag);
    hold.r_diag = config::VectorOr<2>(h.r_diag(), hold.r_diag);
    hold.u_min = s.sim.u_min;
    hold.u_max = s.sim.u_max;
    if (h.has_max_position_error_m()) hold.max_position_error_m = h.max_position_error_m();
    hold.z_min_m = s.sim.z_min_m;
    hold.z_max_m = s.sim.z_max_m;
    if (h.has_z_margin_m()) hold.z_margin_m = h.z_margin_m();
    if (h.has_measurement_timeout_s()) hold.measurement_timeout_s = h.measurement_timeout_s();
    hold.ekf.position_sigma_m = std::max(hold.ekf.position_sigma_m, s.sim.position_noise_sigma_m);
    hold.ekf.theta_sigma_rad = std::max(hold.ekf.theta_sigma_rad, s.sim.theta_noise_sigma_rad);
    hold.ekf.u_min = s.sim.u_min;
    hold.ekf.u_max = s.sim.u_max;
    s.gate.hold = hold;
  }
  const model::InputVector& safe = s.gate.safe_command;
  if ((safe.array() < s.sim.u_min.array()).any() || (safe.array() > s.sim.u_max.array()).any()) {
    throw config::ConfigError(fmt::format(
        "invalid configuration:\n{}: field 'safe_command_n' = [{}, {}]: must lie within the "
        "actuator limits sim.u_min_n [{}, {}] .. sim.u_max_n [{}, {}]",
        path, safe(0), safe(1), s.sim.u_min(0), s.sim.u_min(1), s.sim.u_max(0), s.sim.u_max(1)));
  }
  try {
    CommandGate check(s.gate);  // the hold's LQR is solved here: a weight it cannot use
  } catch (const std::exception& e) {
    throw config::ConfigError("invalid configuration:\n" + path + ": field 'hover_hold': " +
                              e.what());
  }
  s.min_readers = static_cast<int>(c.min_readers_before_start());
  if (s.sim.integration_rate_hz < s.measurement_rate_hz) {
    throw config::ConfigError("invalid configuration:\n" + path +
                                ": field 'measurement_rate_hz': must not exceed "
                                "sim.integration_rate_hz");
  }
  return s;
}

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Latest command as received on the DDS listener thread. Its times are steady_clock's: a
// step of the system clock neither holds a stale command nor drops a live one.
struct CommandInbox {
  std::mutex mutex;
  model::InputVector u = model::InputVector::Zero();
  int64_t last_rx_ns = 0;     // steady clock; 0: none yet
  int64_t stamp_in_force_ns = 0;  // the measurement stamp of the command in force
  fdds::InstanceHandle_t writer_in_force;
  bool released = false;      // the newest command was the tracker's release
  uint64_t accepted = 0;
  uint64_t rejected = 0;      // non-finite, unstamped or stamped in the future
  uint64_t stale = 0;         // computed from too old a measurement
  uint64_t releases = 0;
  uint64_t releases_ignored = 0;
  int64_t max_gap_ns = 0;     // between accepted commands, once armed
  int64_t max_age_ns = 0;     // ClassifyCommand's bound
  // The plant's sample axis is steady_clock + this (set when the plant loop starts; until
  // then the system clock's offset, which no measurement stamp can be ahead of).
  int64_t axis_offset_ns = services::NowNs() - SteadyNs();
  services::LogThrottle reject_log{1.0};
};

// What the loop reads of the inbox once per wake-up.
struct InboxSnapshot {
  CommandGate::Received received;
  uint64_t accepted = 0;
  uint64_t rejected = 0;
  uint64_t stale = 0;
  uint64_t releases = 0;
  uint64_t releases_ignored = 0;
  int64_t max_gap_ns = 0;
};

InboxSnapshot Read(CommandInbox* inbox) {
  std::lock_guard<std::mutex> lock(inbox->mutex);
  return {{inbox->last_rx_ns, inbox->u, inbox->released}, inbox->accepted, inbox->rejected,
          inbox->stale, inbox->releases, inbox->releases_ignored, inbox->max_gap_ns};
}

// Commands as ClassifyCommand sorts them: refused ones are counted and logged (the previous
// command stays), a release of the command in force hands the plant to its hold at once.
services::ReaderCallbacks<msg::Command> CommandCallbacks(CommandInbox* inbox) {
  services::ReaderCallbacks<msg::Command> callbacks;
  callbacks.on_sample = [inbox](const msg::Command& c, const services::ReceivedInfo& info) {
    const model::InputVector u = services::FromMsg(c);
    const int64_t rx_ns = SteadyNs();
    std::lock_guard<std::mutex> lock(inbox->mutex);
    const int64_t axis_ns = rx_ns + inbox->axis_offset_ns;
    const CommandInForce in_force{inbox->last_rx_ns != 0, inbox->stamp_in_force_ns,
                                  inbox->writer_in_force == info.publication_handle};
    const CommandVerdict verdict =
        ClassifyCommand(u, c.mode() == msg::CONTROL_MODE_WATCHDOG, c.measurement_stamp_ns(),
                        axis_ns, inbox->max_age_ns, in_force);
    switch (verdict) {
      case CommandVerdict::kAccept:
        break;
      case CommandVerdict::kRelease:
        inbox->releases += inbox->released ? 0 : 1;
        inbox->released = true;
        return;
      case CommandVerdict::kReleaseIgnored:
        ++inbox->releases_ignored;
        return;
      case CommandVerdict::kNonFinite:
      case CommandVerdict::kStale:
      case CommandVerdict::kUnstamped:
      case CommandVerdict::kFuture: {
        const bool stale = verdict == CommandVerdict::kStale;
        ++(stale ? inbox->stale : inbox->rejected);
        uint64_t held = 0;
        if (inbox->reject_log.Allow(rx_ns, &held)) {
          const double offset_ms =
              1e-6 * static_cast<double>(axis_ns - c.measurement_stamp_ns());
          spdlog::warn("refused a command from '{}': {}{} ({} invalid and {} stale refused in "
                       "all, {} not logged)",
                       c.header().source(), ToString(verdict),
                       stale ? fmt::format(" (its measurement is {:.1f} ms old)", offset_ms)
                       : verdict == CommandVerdict::kFuture
                           ? fmt::format(" (stamped {:.1f} ms ahead of this plant)", -offset_ms)
                           : std::string(),
                       inbox->rejected, inbox->stale, held);
        }
        return;
      }
    }
    if (inbox->last_rx_ns != 0) {
      inbox->max_gap_ns = std::max(inbox->max_gap_ns, rx_ns - inbox->last_rx_ns);
    }
    inbox->u = u;
    inbox->last_rx_ns = rx_ns;
    inbox->stamp_in_force_ns = c.measurement_stamp_ns();
    inbox->writer_in_force = info.publication_handle;
    inbox->released = false;
    ++inbox->accepted;
  };
  return callbacks;
}

void LogGate(const CommandGate::Output& gated, const CommandGate& gate,
             const CommandGateConfig& config, const InboxSnapshot& commands) {
  if (gated.just_armed) spdlog::info("first command received: the plant is live");
  if (!gated.changed_from) return;
  const double silence_ms = 1e-6 * static_cast<double>(gated.silence_ns);
  const std::string why =
      commands.received.released
          ? std::string("the tracker released control (its estimates stopped)")
          : fmt::format("no command for {:.1f} ms (timeout {:.0f} ms)", silence_ms,
                        config.command_timeout_s * 1e3);
  switch (gated.rung) {
    case Rung::kHold:
      if (*gated.changed_from == Rung::kSafe) {
        spdlog::warn("measurements usable again: hover hold at x {:.3f} m, z {:.3f} m",
                     gate.hold()->hold_x_m(), gate.hold()->hold_z_m());
      } else {
        spdlog::warn("{}: hover hold at x {:.3f} m, z {:.3f} m on io_bridge's own estimate", why,
                     gate.hold()->hold_x_m(), gate.hold()->hold_z_m());
      }
      break;
    case Rung::kSafe:
      spdlog::warn("{}{}: applying the open-loop safe command ({:.2f}, {:.2f}) N", why,
                   gate.hold() != nullptr ? ", and no measurement fused recently enough to hold"
                                          : "",
                   config.safe_command(0), config.safe_command(1));
      break;
    case Rung::kCommand:
      if (*gated.changed_from != Rung::kHeld) {
        spdlog::info("commands resumed: leaving the {}", ToString(*gated.changed_from));
      }
      break;
    case Rung::kHeld:
      break;
  }
}

msg::PlantGuard ToMsg(Rung rung) {
  switch (rung) {
    case Rung::kCommand:
      return msg::PLANT_GUARD_COMMAND;
    case Rung::kHold:
      return msg::PLANT_GUARD_HOLD;
    case Rung::kSafe:
      return msg::PLANT_GUARD_SAFE;
    case Rung::kHeld:
      break;
  }
  return msg::PLANT_GUARD_HELD;
}

// The plant's writers and the samples they send at each tick.
class PlantOutputs {
 public:
  PlantOutputs(services::Participant& participant, const BridgeSettings& settings)
      : measurement_writer_(participant, topics::kMeasurement, topics::kMeasurementWriter),
        truth_writer_(participant, topics::kTruth, topics::kTruthWriter),
        measurement_every_(std::max<int64_t>(
            1, std::llround(settings.sim.integration_rate_hz / settings.measurement_rate_hz))),
        truth_every_(std::max<int64_t>(
            1, std::llround(settings.sim.integration_rate_hz / settings.truth_rate_hz))) {}

  /// Discovery, not a fixed sleep: waits for `readers` readers of both, saying so every 5 s.
  /// False when a stop was requested first.
  bool WaitForReaders(int readers) {
    if (readers <= 0) return true;
    spdlog::info("waiting for {} readers of measurement and truth before publishing", readers);
    while (!measurement_writer_.WaitForMatched(readers, std::chrono::seconds(5)) ||
           !truth_writer_.WaitForMatched(readers, std::chrono::seconds(5))) {
      if (services::ShutdownRequested()) return false;
      spdlog::info("still waiting: measurement has {} readers, truth {}",
                   measurement_writer_.matched(), truth_writer_.matched());
    }
    return true;
  }

  /// The samples due at `tick`, stamped sample_ns; every measurement also goes to the gate.
  void Publish(int64_t tick, int64_t sample_ns, Simulator& sim, CommandGate* gate,
               const InboxSnapshot& commands) {
    if (tick % measurement_every_ == 0) {
      // The period of the measurement step, on the loop's own clock: what a blocked send
      // or a stall of this process shows in.
      const int64_t now_ns = SteadyNs();
      if (last_measurement_ns_ != 0) step_ms_.Add(1e-6 * static_cast<double>(now_ns - last_measurement_ns_));
      last_measurement_ns_ = now_ns;
      const model::PositionVector y = sim.Measure();
      gate->OnMeasurement(sim.time_s(), y);
      services::ToMsg(y, &measurement_);
      measurement_.sample_time_ns(sample_ns);
      measurement_writer_.Publish(measurement_);
    }
    if (tick % truth_every_ == 0) {
      truth_.sample_time_ns(sample_ns);
      for (int i = 0; i < model::kStateDim; ++i) truth_.state()[i] = sim.truth()(i);
      truth_.applied_input()[0] = sim.applied()(0);
      truth_.applied_input()[1] = sim.applied()(1);
      truth_.armed(gate->armed());
      truth_.safe_command_active(gate->safe_active());
      truth_.guard(ToMsg(gate->rung()));
      truth_.commands_received(commands.accepted);
      truth_.commands_rejected(commands.rejected);
      truth_.commands_stale(commands.stale);
      truth_.max_command_gap_ns(commands.max_gap_ns);
      const bool holding = gate->rung() == Rung::kHold;
      truth_.hold_point()[0] = holding ? gate->hold()->hold_x_m() : std::nan("");
      truth_.hold_point()[1] = holding ? gate->hold()->hold_z_m() : std::nan("");
      truth_writer_.Publish(truth_);
    }
  }

  uint64_t measurements() const { return measurement_writer_.published(); }
  const services::SampleStats& step_ms() const { return step_ms_; }
  uint64_t truths() const { return truth_writer_.published(); }

 private:
  services::Writer<msg::MeasurementPubSubType> measurement_writer_;
  services::Writer<msg::TruthPubSubType> truth_writer_;
  int64_t measurement_every_;
  int64_t truth_every_;
  msg::Measurement measurement_;
  msg::Truth truth_;
  int64_t last_measurement_ns_ = 0;
  // The newest 2^16 steps (5.5 min at 200 Hz, 512 kB): a whole flight's would grow 8 bytes
  // a step (2.9 MB in 30 min); the maximum covers every step.
  services::SampleStats step_ms_{1 << 16};
};

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::IoBridge>(node.config_path, node.config_overrides);
  const BridgeSettings settings = FromConfig(config, node.config_path);
  Simulator sim(settings.sim);  // validates the plant configuration
  CommandGate gate(settings.gate);
  spdlog::info("sim backend: {:.0f} Hz RK4, measurements {:.0f} Hz; commands stopped or released "
               "for {:.0f} ms: {}; open-loop safe command ({:.2f}, {:.2f}) N{}",
               settings.sim.integration_rate_hz, settings.measurement_rate_hz,
               settings.gate.command_timeout_s * 1e3,
               settings.gate.hold ? "hover hold on io_bridge's own estimate" : "safe command",
               settings.gate.safe_command(0), settings.gate.safe_command(1),
               settings.gate.hold ? fmt::format(" only after {:.0f} ms without a fused measurement",
                                                settings.gate.hold->measurement_timeout_s * 1e3)
                                  : std::string());

  services::Participant participant(services::MakeParticipantOptions(node));
  if (!participant.secure()) {
    spdlog::warn("plain DDS: anyone who can send a datagram to this host's DDS ports can command "
                 "the plant; run with --security DIR (docs/security.md)");
  }
  PlantOutputs outputs(participant, settings);
  CommandInbox inbox;
  inbox.max_age_ns = static_cast<int64_t>(settings.gate.command_timeout_s * 1e9);
  services::Reader<msg::CommandPubSubType> command_reader(participant, topics::kCommand,
                                                          topics::kCommandReader,
                                                          CommandCallbacks(&inbox));
  if (!outputs.WaitForReaders(settings.min_readers)) return services::kExitOk;

  const double dt_s = 1.0 / settings.sim.integration_rate_hz;
  const int64_t period_ns = static_cast<int64_t>(dt_s * 1e9);
  const int64_t epoch_ns = NowNs();
  const int64_t steady_start_ns = SteadyNs();
  services::LogThrottle overrun_log(5.0);
  constexpr int64_t kMaxCatchUpSteps = 200;
  CatchUpStepper stepper(period_ns, kMaxCatchUpSteps, steady_start_ns);
  {
    // Sample stamps are epoch + the stepper's schedule, so never ahead of this axis.
    std::lock_guard<std::mutex> lock(inbox.mutex);
    inbox.axis_offset_ns = epoch_ns - steady_start_ns;
  }

  if (!gate.armed()) spdlog::info("holding the initial state until the first command");
  while (!services::ShutdownRequested()) {
    const int64_t now_ns = SteadyNs();
    // How late this wake-up is: a stall of this process (or of the whole machine) delays
    // the commands' arrival just as much, and is not the tracker's silence.
    const int64_t lateness_ns = stepper.LatenessNs(now_ns);
    const InboxSnapshot commands = Read(&inbox);
    const CommandGate::Output gated = gate.Update(now_ns, lateness_ns, sim.time_s(), commands.received);
    if (gated.just_armed) {
      std::lock_guard<std::mutex> lock(inbox.mutex);
      inbox.max_gap_ns = 0;  // gaps count from arming on
    }
    LogGate(gated, gate, settings.gate, commands);
    if (gated.armed) sim.SetCommand(gated.command);
    const CatchUpStepper::Steps steps = stepper.Owed(SteadyNs());
    uint64_t held = 0;
    if (steps.paused && overrun_log.Allow(now_ns, &held)) {
      spdlog::warn("real-time loop stalled for {:.1f} ms: plant paused ({} stalls)",
                   1e-6 * static_cast<double>(steps.stalled_ns), stepper.pauses());
    }
    for (int64_t k = 0; k < steps.count; ++k) {
      if (gated.armed) sim.Step(dt_s);
      stepper.Stepped();
      // Sample times: the tick's due time on the wall-clock axis fixed at start-up.
      const int64_t sample_ns = epoch_ns + stepper.ScheduleShiftNs() + stepper.tick() * period_ns;
      outputs.Publish(stepper.tick(), sample_ns, sim, &gate, commands);
    }
    std::this_thread::sleep_until(
        std::chrono::steady_clock::time_point(std::chrono::nanoseconds(stepper.NextWakeNs())));
  }
  const InboxSnapshot final_counts = Read(&inbox);
  spdlog::info("stopping after {:.1f} s: {} measurements and {} truth samples published, {} "
               "commands accepted, {} invalid and {} stale refused, {} releases ({} ignored); "
               "hover hold entered {} times, safe command {} times; {} stalls",
               1e-9 * static_cast<double>(SteadyNs() - steady_start_ns), outputs.measurements(),
               outputs.truths(), final_counts.accepted, final_counts.rejected, final_counts.stale,
               final_counts.releases, final_counts.releases_ignored, gate.hold_entries(),
               gate.safe_entries(), stepper.pauses());
  const services::SampleStats& step = outputs.step_ms();
  spdlog::info("measurement step period: p50 {:.3f} ms, p99 {:.3f} ms over the last {} steps, "
               "max {:.3f} ms over {} steps",
               step.Percentile(50), step.Percentile(99), step.kept(), step.Max(), step.count());
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::io_bridge

int main(int argc, char** argv) {
  return harrier::services::RunNode("io_bridge", argc, argv, /*config_required=*/true, nullptr,
                                    harrier::io_bridge::Run);
}
