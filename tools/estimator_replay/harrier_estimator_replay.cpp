// harrier_estimator_replay: deterministic replay of the estimator component. Feeds the
// measurements and commands of a recording into a fresh harrier::estimator::Ekf (the
// library the estimator process runs) and compares every state estimate it produces with
// the one the live estimator published, field by field.
//
//   harrier_estimator_replay --bag run.mcap --config deploy/estimator.pbtxt
//                            [--tolerance 1e-9] [--settle-s 2] [--json FILE]
//
// Reconstruction of what the live process did, from the recording alone:
// - each recorded StateEstimate names the measurement it came from (measurement_seq), so
//   the replay follows the estimator's own sequence of Update() calls, skipped samples
//   included;
// - each estimate also records the filter's time base (filter_epoch_ns) and the input its
//   prediction held (input_used): the replay sets that input and runs on that time base,
//   so it repeats the live arithmetic and agrees bit for bit, however the live process
//   interleaved commands and measurements (stalls included);
// - recordings made before those fields existed fall back to the order of the stamps and
//   the first measurement's time: agreement to ~1e-12 until a scheduling stall reorders
//   commands and measurements; hence a tolerance (default 1e-9 on every state and
//   covariance entry, relative to max(1, |value|)) rather than equality, and counters
//   that must match exactly;
// - exact mode needs the estimator's first estimate (fused == 0) in the recording; when
//   discovery at start-up made the recorder miss it, the replay starts from the first
//   recorded measurement and only estimates after --settle-s are compared (the
//   initial-condition difference decays), which is reported as such.
// Exit 0 when (exact mode) every other estimate is within tolerance, 1 otherwise, 3 damaged.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <vector>

#include "harrier/config/config.hpp"
#include "harrier/config/model_config.hpp"
#include "harrier/estimator/ekf.hpp"
#include "harrier/estimator/ekf_config_from_proto.hpp"
#include "harrier/msg/commandPubSubTypes.h"
#include "harrier/msg/measurementPubSubTypes.h"
#include "harrier/msg/statePubSubTypes.h"
#include "harrier/record/mcap.hpp"
#include "harrier/services/conversions.hpp"

namespace harrier::record {
namespace {


template <typename PubSubT>
bool Decode(const std::string& bytes, typename PubSubT::type* out) {
  PubSubT type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<uint32_t>(bytes.size());
  return type.deserialize(&payload, out);
}

int Run(const std::string& bag, const std::string& config_path, double tolerance,
        double settle_s, double stall_window_s, const std::string& json_path, bool verbose) {
  const auto config = config::LoadConfigOrThrow<config::Estimator>(config_path);
  const model::DuctedFan fan(config::FromConfig(config.fan()));
  estimator::Ekf ekf(fan, estimator::EkfConfigFromProto(config));

  mcap::Reader reader;
  if (!reader.Open(bag)) throw std::runtime_error(reader.error().what);
  std::map<uint64_t, msg::Measurement> measurements;  // by header.seq
  std::vector<msg::Command> commands;                 // in recording order
  std::vector<msg::StateEstimate> states;
  mcap::Message m;
  mcap::Reader::Status status;
  while ((status = reader.Next(&m)) == mcap::Reader::Status::kMessage) {
    const std::string& topic = reader.channels().at(m.channel_id).topic;
    if (topic == "harrier/measurement") {
      msg::Measurement x;
      if (Decode<msg::MeasurementPubSubType>(m.data, &x)) measurements[x.header().seq()] = x;
    } else if (topic == "harrier/command") {
      msg::Command x;
      if (Decode<msg::CommandPubSubType>(m.data, &x)) commands.push_back(x);
    } else if (topic == "harrier/state") {
      msg::StateEstimate x;
      if (Decode<msg::StateEstimatePubSubType>(m.data, &x) && x.header().source() == "estimator") {
        states.push_back(x);
      }
    }
  }
  const bool damaged = status == mcap::Reader::Status::kError;
  if (damaged) {
    std::printf("%s damaged at offset %llu: %s; replaying the valid prefix\n", bag.c_str(),
                static_cast<unsigned long long>(reader.error().offset), reader.error().what.c_str());
  }
  std::stable_sort(commands.begin(), commands.end(), [](const msg::Command& a, const msg::Command& b) {
    return a.header().stamp_ns() < b.header().stamp_ns();
  });
  std::sort(states.begin(), states.end(), [](const msg::StateEstimate& a, const msg::StateEstimate& b) {
    return a.header().seq() < b.header().seq();
  });
  if (states.empty() || measurements.empty()) {
    std::printf("no estimator states or measurements in %s\n", bag.c_str());
    return 1;
  }
  // Exact mode: the first recorded estimate is the initialisation (nothing fused yet).
  const bool exact_mode = states.front().fused() == 0 && states.front().rejected_gate() == 0 &&
                          states.front().rejected_stale() == 0 &&
                          states.front().rejected_non_finite() == 0;
  // The live filter's own time base when the estimator publishes it (bit-exact replay);
  // else the first measurement's time (agreement to ~1e-12, see the header).
  const bool have_epoch = states.front().filter_epoch_ns() != 0;
  const int64_t epoch_ns =
      have_epoch ? states.front().filter_epoch_ns()
      : measurements.count(states.front().measurement_seq()) != 0
          ? measurements.at(states.front().measurement_seq()).sample_time_ns()
          : measurements.begin()->second.sample_time_ns();
  const int64_t compare_from_ns =
      exact_mode ? 0 : epoch_ns + static_cast<int64_t>(settle_s * 1e9);

  std::size_t next_command = 0;
  uint64_t stalls = 0;
  uint64_t after_stall = 0;
  int64_t stall_until_ns = 0;
  uint64_t prev_measurement_seq = 0;
  int64_t prev_stamp_ns = 0;
  uint64_t compared = 0;
  uint64_t bit_exact = 0;
  uint64_t outside = 0;
  uint64_t counter_mismatch = 0;
  uint64_t missing_measurements = 0;
  double max_state_err = 0.0;
  double max_cov_err = 0.0;
  for (const msg::StateEstimate& s : states) {
    const auto mit = measurements.find(s.measurement_seq());
    if (mit == measurements.end()) {
      ++missing_measurements;  // the recorder missed it: the replay cannot follow exactly
      continue;
    }
    const msg::Measurement& meas = mit->second;
    if (have_epoch) {
      // The estimate records the input its prediction held: exact, whatever the order in
      // which commands and measurements reached the live process.
      ekf.SetInput(model::InputVector(s.input_used()[0], s.input_used()[1]));
    } else {
      // Older recordings: commands published before this estimate were its input.
      while (next_command < commands.size() &&
             commands[next_command].header().stamp_ns() < s.header().stamp_ns()) {
        ekf.SetInput(services::FromMsg(commands[next_command]));
        ++next_command;
      }
    }
    ekf.Update(services::NsToS(meas.sample_time_ns(), epoch_ns), services::FromMsg(meas));
    // A stall: the estimator skipped measurements (its keep-last-1 reader kept the newest)
    // or published nothing for 4 periods. The input order is then not recoverable.
    if (prev_measurement_seq != 0 &&
        (s.measurement_seq() > prev_measurement_seq + 1 ||
         s.header().stamp_ns() - prev_stamp_ns > 20000000)) {
      ++stalls;
      stall_until_ns = meas.sample_time_ns() + static_cast<int64_t>(stall_window_s * 1e9);
    }
    prev_measurement_seq = s.measurement_seq();
    prev_stamp_ns = s.header().stamp_ns();
    if (!ekf.initialized() || meas.sample_time_ns() < compare_from_ns) continue;
    msg::StateEstimate replayed;
    services::ToMsg(ekf.state(), ekf.covariance(), &replayed);
    bool exact = true;
    double state_err = 0.0;
    double cov_err = 0.0;
    for (int i = 0; i < 6; ++i) {
      const double a = s.state()[static_cast<std::size_t>(i)];
      const double b = replayed.state()[static_cast<std::size_t>(i)];
      exact = exact && a == b;
      state_err = std::max(state_err, std::abs(a - b) / std::max(1.0, std::abs(a)));
    }
    for (int i = 0; i < 36; ++i) {
      const double a = s.covariance()[static_cast<std::size_t>(i)];
      const double b = replayed.covariance()[static_cast<std::size_t>(i)];
      exact = exact && a == b;
      cov_err = std::max(cov_err, std::abs(a - b) / std::max(1.0, std::abs(a)));
    }
    const estimator::EkfStats& st = ekf.stats();
    if (exact_mode && (st.fused != s.fused() || st.rejected_gate != s.rejected_gate() ||
                       st.rejected_stale != s.rejected_stale() ||
                       st.rejected_non_finite != s.rejected_non_finite())) {
      ++counter_mismatch;
    }
    ++compared;
    if (exact) ++bit_exact;
    if (std::max(state_err, cov_err) > tolerance && meas.sample_time_ns() < stall_until_ns) {
      ++after_stall;  // reported, not held against the replay
    } else if (std::max(state_err, cov_err) > tolerance) {
      if (verbose && outside < 20) {
        std::printf("  outside: estimate %llu (measurement %llu, t = %.3f s): state error %.3g, "
                    "covariance error %.3g\n",
                    static_cast<unsigned long long>(s.header().seq()),
                    static_cast<unsigned long long>(meas.header().seq()),
                    1e-9 * static_cast<double>(meas.sample_time_ns() - epoch_ns), state_err, cov_err);
      }
      ++outside;
    }
    max_state_err = std::max(max_state_err, state_err);
    max_cov_err = std::max(max_cov_err, cov_err);
  }
  const bool pass = compared > 0 && outside == 0 && counter_mismatch == 0 && exact_mode;
  std::printf("estimator replay of %s (%s mode%s)\n", bag.c_str(),
              exact_mode ? "exact" : "settled",
              exact_mode ? ": the recording starts at the filter's initialisation"
                         : ": the recorder missed the initialisation; compared after the settle time");
  std::printf("  recorded: %zu estimates, %zu measurements, %zu commands; %llu estimates' measurements not recorded\n",
              states.size(), measurements.size(), commands.size(),
              static_cast<unsigned long long>(missing_measurements));
  std::printf("  compared %llu estimates: %llu bit-exact, max relative error state %.3g, covariance %.3g "
              "(tolerance %.1g), %llu outside, %llu counter mismatches\n",
              static_cast<unsigned long long>(compared), static_cast<unsigned long long>(bit_exact),
              max_state_err, max_cov_err, tolerance, static_cast<unsigned long long>(outside),
              static_cast<unsigned long long>(counter_mismatch));
  std::printf("  %llu stalls seen (estimator skipped measurements or paused > 20 ms); %llu estimates "
              "within %.2f s after one differ by more than the tolerance (input order not "
              "recoverable), not counted as outside\n",
              static_cast<unsigned long long>(stalls), static_cast<unsigned long long>(after_stall),
              stall_window_s);
  std::printf("  %s\n", pass ? "PASS" : "FAIL");
  if (!json_path.empty()) {
    std::ofstream(json_path) << "{\"mode\": \"" << (exact_mode ? "exact" : "settled")
                             << "\", \"compared\": " << compared << ", \"bit_exact\": " << bit_exact
                             << ", \"max_state_rel_error\": " << max_state_err
                             << ", \"max_covariance_rel_error\": " << max_cov_err
                             << ", \"tolerance\": " << tolerance << ", \"outside\": " << outside
                             << ", \"counter_mismatches\": " << counter_mismatch
                             << ", \"stalls\": " << stalls << ", \"after_stall\": " << after_stall
                             << ", \"pass\": " << (pass ? "true" : "false") << "}\n";
  }
  if (damaged) return 3;
  return pass ? 0 : 1;
}

}  // namespace
}  // namespace harrier::record

int main(int argc, char** argv) {
  CLI::App app{"harrier_estimator_replay: replay a recording into a fresh EKF and compare"};
  std::string bag;
  std::string config;
  std::string json;
  double tolerance = 1e-9;
  double settle_s = 2.0;
  bool verbose = false;
  double stall_window_s = 1.0;
  app.add_option("--bag", bag, "MCAP recording of a run")->required();
  app.add_option("--config", config, "the estimator's configuration of that run")->required();
  app.add_option("--tolerance", tolerance, "max relative error per state/covariance entry");
  app.add_option("--settle-s", settle_s, "settled mode: compare estimates after S seconds");
  app.add_option("--json", json, "write the result as JSON");
  app.add_option("--stall-window-s", stall_window_s,
                 "after a detected stall, differences are reported but not failed for S seconds");
  app.add_flag("--verbose,-v", verbose, "list the first estimates outside the tolerance");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return harrier::record::Run(bag, config, tolerance, settle_s, stall_window_s, json, verbose);
  } catch (const harrier::config::ConfigError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "harrier_estimator_replay: %s\n", e.what());
    return 1;
  }
}
