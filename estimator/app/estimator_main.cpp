// estimator: the EKF process. Fuses each position measurement as it arrives (on the DDS
// listener thread, for the lowest latency) with the latest applied command as the input,
// and publishes the estimate with its covariance and provenance.
#include <spdlog/spdlog.h>

#include <mutex>
#include <optional>
#include <string>

#include "estimator_config.pb.h"
#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/estimator/ekf.hpp"
#include "harrier/estimator/ekf_config_from_proto.hpp"
#include "harrier/estimator/model_customizer.hpp"
#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/customizationPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/planner_statusPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/services/conversions.hpp"
#include "harrier/services/customization_conversions.hpp"
#include "harrier/services/dds.hpp"
#include "harrier/services/log.hpp"
#include "harrier/services/node.hpp"
#include "harrier/services/topics.hpp"

namespace harrier::estimator {
namespace {

namespace topics = services::topics;

int Run(const services::NodeOptions& node) {
  const auto config = config::LoadConfigOrThrow<config::Estimator>(node.config_path, node.config_overrides);
  const model::DuctedFan fan(config::FromConfig(config.fan()));
  Ekf ekf(fan, EkfConfigFromProto(config));  // throws std::invalid_argument on a bad config

  services::Participant participant(services::MakeParticipantOptions(node));
  services::Writer<msg::StateEstimatePubSubType> state_writer(participant, topics::kState,
                                                              topics::kStateWriter);
  std::mutex mutex;  // guards ekf, the epoch and the outgoing sample
  const int64_t epoch_ns = services::NowNs();
  msg::StateEstimate out;
  services::LogThrottle reject_log(1.0);
  services::LogThrottle input_log(1.0);
  uint64_t input_command_seq = 0;

  // A customization's model parameters (customization.idl) replace the filter's model, as
  // the planners decide (ModelCustomizer).
  const uint32_t vehicle_id = config.vehicle_id();
  ModelCustomizer customizer(fan.params(), config.customization_from_planners());
  const auto log_change = [](const std::optional<ModelChange>& c) {
    if (!c) return;
    if (c->applied) {
      spdlog::info("customization {} in force: mass {} kg, inertia {} kg m^2, weight {} N", c->version,
                   c->params.mass_kg, c->params.inertia_kg_m2, c->params.mg_eff_n);
    } else {
      spdlog::warn("customization {} refused ({} stays in force): {}", c->version, c->in_force, c->reason);
    }
  };
  services::ReaderCallbacks<msg::Customization> customization_callbacks;
  customization_callbacks.on_sample = [&](const msg::Customization& m, const services::ReceivedInfo& info) {
    if (m.vehicle_id() != vehicle_id) return;
    model::Customization c;
    std::string error;
    if (!services::FromMsg(m, &c, &error)) c.version = m.version();
    std::lock_guard<std::mutex> lock(mutex);
    log_change(customizer.OnCustomization(c, error, ekf.state()(model::kX), ekf.state()(model::kZ),
                                          info.receive_ns, &ekf, m.header().source().to_string()));
  };
  services::ReaderCallbacks<msg::PlannerStatus> status_callbacks;
  status_callbacks.on_sample = [&](const msg::PlannerStatus& p, const services::ReceivedInfo& info) {
    if (p.vehicle_id() != vehicle_id) return;
    const model::PlannerReport report{p.planner_id().to_string(), p.ownership_strength(), p.publishing(),
                                      p.customization_version(), info.receive_ns};
    std::lock_guard<std::mutex> lock(mutex);
    log_change(customizer.OnPlannerStatus(report, &ekf));
  };
  services::ReaderCallbacks<msg::Command> command_callbacks;
  command_callbacks.on_sample = [&](const msg::Command& c, const services::ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex);
    if (ekf.SetInput(services::FromMsg(c))) {
      input_command_seq = c.header().seq();
    } else if (input_log.Allow(info.receive_ns)) {
      spdlog::warn("ignored a non-finite command as EKF input");
    }
  };
  services::ReaderCallbacks<msg::Measurement> measurement_callbacks;
  measurement_callbacks.on_sample = [&](const msg::Measurement& m,
                                        const services::ReceivedInfo& info) {
    std::lock_guard<std::mutex> lock(mutex);
    const double t_s = services::NsToS(m.sample_time_ns(), epoch_ns);
    const MeasurementStatus status = ekf.Update(t_s, services::FromMsg(m));
    if (status != MeasurementStatus::kFused && status != MeasurementStatus::kInitialized) {
      uint64_t held = 0;
      if (reject_log.Allow(info.receive_ns, &held)) {
        const EkfStats& s = ekf.stats();
        spdlog::warn("measurement {} {} (x {:.4f}, z {:.4f}, theta {:.4f}, NIS {:.1f}); refused so "
                     "far: {} non-finite, {} gated, {} stale ({} not logged)",
                     m.header().seq(), ToString(status), m.x_m(), m.z_m(), m.theta_rad(),
                     ekf.last_nis(), s.rejected_non_finite, s.rejected_gate, s.rejected_stale,
                     held);
      }
    } else if (status == MeasurementStatus::kInitialized) {
      spdlog::info("filter initialised from measurement {}", m.header().seq());
    }
    if (!ekf.initialized()) return;
    out.valid(true);
    out.sample_time_ns(services::SToNs(ekf.time(), epoch_ns));
    services::ToMsg(ekf.state(), ekf.covariance(), &out);
    out.measurement_stamp_ns(m.header().stamp_ns());
    out.measurement_seq(m.header().seq());
    const EkfStats& s = ekf.stats();
    out.fused(s.fused);
    out.rejected_non_finite(s.rejected_non_finite);
    out.rejected_gate(s.rejected_gate);
    out.rejected_stale(s.rejected_stale);
    out.filter_epoch_ns(epoch_ns);
    out.input_used()[0] = ekf.input()(0);
    out.input_used()[1] = ekf.input()(1);
    out.input_command_seq(input_command_seq);
    out.customization_version(customizer.in_force());
    state_writer.Publish(out);
  };
  // Following the planners, the versions they have in force (with their content); alone,
  // the operator's.
  const bool follow = config.customization_from_planners();
  services::Reader<msg::CustomizationPubSubType> customization_reader(
      participant, follow ? topics::kCustomizationInForce : topics::kCustomization,
      follow ? topics::kCustomizationInForceReader : topics::kCustomizationReader,
      customization_callbacks);
  std::optional<services::Reader<msg::PlannerStatusPubSubType>> status_reader;
  if (config.customization_from_planners()) {
    status_reader.emplace(participant, topics::kPlannerStatus, topics::kPlannerStatusReader, status_callbacks);
  }
  services::Reader<msg::CommandPubSubType> command_reader(
      participant, topics::kCommand, topics::kCommandReader, command_callbacks);
  services::Reader<msg::MeasurementPubSubType> measurement_reader(
      participant, topics::kMeasurement, topics::kMeasurementReader, measurement_callbacks);

  while (!services::WaitForShutdown(std::chrono::seconds(1))) {
  }
  std::lock_guard<std::mutex> lock(mutex);
  const EkfStats& s = ekf.stats();
  spdlog::info("stopping: {} fused, {} re-initialisations, refused {} non-finite, {} gated, {} "
               "stale; {} estimates published",
               s.fused, s.initialized, s.rejected_non_finite, s.rejected_gate, s.rejected_stale,
               state_writer.published());
  return services::kExitOk;
}

}  // namespace
}  // namespace harrier::estimator

int main(int argc, char** argv) {
  return harrier::services::RunNode("estimator", argc, argv, /*config_required=*/true, nullptr,
                                    harrier::estimator::Run);
}
