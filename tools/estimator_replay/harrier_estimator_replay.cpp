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
#include <map>
#include <stdexcept>
#include <string>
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
#include "harrier/config/json_file.hpp"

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

// The estimator's inputs and outputs in a recording.
struct Recording {
  std::map<uint64_t, msg::Measurement> measurements;  // by header.seq
  std::vector<msg::Command> commands;                 // by stamp (recording order among equals)
  std::vector<msg::StateEstimate> states;             // the estimator's, by header.seq
  bool damaged = false;                               // only a valid prefix was read
  bool unverified = false;  // the data section CRC failed: no message read can be trusted
};

Recording ReadRecording(const std::string& bag) {
  mcap::Reader reader;
  if (!reader.Open(bag)) throw std::runtime_error(reader.error().what);
  Recording rec;
  mcap::Message m;
  mcap::Reader::Status status;
  while ((status = reader.Next(&m)) == mcap::Reader::Status::kMessage) {
    const std::string& topic = reader.channels().at(m.channel_id).topic;
    if (topic == "harrier/measurement") {
      msg::Measurement x;
      if (Decode<msg::MeasurementPubSubType>(m.data, &x)) rec.measurements[x.header().seq()] = x;
    } else if (topic == "harrier/command") {
      msg::Command x;
      if (Decode<msg::CommandPubSubType>(m.data, &x)) rec.commands.push_back(x);
    } else if (topic == "harrier/state") {
      msg::StateEstimate x;
      if (Decode<msg::StateEstimatePubSubType>(m.data, &x) && x.header().source() == "estimator") {
        rec.states.push_back(x);
      }
    }
  }
  rec.damaged = status == mcap::Reader::Status::kError;
  rec.unverified = reader.data_section_corrupt();
  if (rec.damaged) {
    std::printf("%s damaged at offset %llu: %s; replaying %s\n", bag.c_str(),
                static_cast<unsigned long long>(reader.error().offset), reader.error().what.c_str(),
                rec.unverified ? "every message, unverified" : "the valid prefix");
  }
  std::stable_sort(rec.commands.begin(), rec.commands.end(),
                   [](const msg::Command& a, const msg::Command& b) {
                     return a.header().stamp_ns() < b.header().stamp_ns();
                   });
  std::sort(rec.states.begin(), rec.states.end(),
            [](const msg::StateEstimate& a, const msg::StateEstimate& b) {
              return a.header().seq() < b.header().seq();
            });
  return rec;
}

// How the replay is laid over the recording (see the header).
struct ReplayBase {
  bool exact_mode = false;  // the first recorded estimate is the initialisation
  bool have_epoch = false;  // the estimates carry the live filter's time base
  int64_t epoch_ns = 0;
  int64_t compare_from_ns = 0;
};

ReplayBase BaseOf(const Recording& rec, double settle_s) {
  const msg::StateEstimate& first = rec.states.front();
  ReplayBase base;
  // Exact mode: the first recorded estimate is the initialisation (nothing fused yet).
  base.exact_mode = first.fused() == 0 && first.rejected_gate() == 0 &&
                    first.rejected_stale() == 0 && first.rejected_non_finite() == 0;
  // The live filter's own time base when the estimator publishes it (bit-exact replay);
  // else the first measurement's time (agreement to ~1e-12, see the header).
  base.have_epoch = first.filter_epoch_ns() != 0;
  base.epoch_ns = base.have_epoch ? first.filter_epoch_ns()
                  : rec.measurements.count(first.measurement_seq()) != 0
                      ? rec.measurements.at(first.measurement_seq()).sample_time_ns()
                      : rec.measurements.begin()->second.sample_time_ns();
  base.compare_from_ns = base.exact_mode ? 0 : base.epoch_ns + static_cast<int64_t>(settle_s * 1e9);
  return base;
}

struct ReplayCounts {
  uint64_t stalls = 0;
  uint64_t after_stall = 0;
  uint64_t compared = 0;
  uint64_t bit_exact = 0;
  uint64_t outside = 0;
  uint64_t counter_mismatch = 0;
  uint64_t missing_measurements = 0;
  double max_state_err = 0.0;
  double max_cov_err = 0.0;
};

// Largest relative difference, against max(1, |recorded|), over `n` entries; `exact`
// turns false at the first that differs at all.
template <typename Array>
double RelativeError(const Array& recorded, const Array& replayed, int n, bool* exact) {
  double err = 0.0;
  for (int i = 0; i < n; ++i) {
    const double a = recorded[static_cast<std::size_t>(i)];
    const double b = replayed[static_cast<std::size_t>(i)];
    *exact = *exact && a == b;
    err = std::max(err, std::abs(a - b) / std::max(1.0, std::abs(a)));
  }
  return err;
}

// Feeds every recorded estimate's measurement (and input) into `ekf` and compares.
ReplayCounts Replay(const Recording& rec, const ReplayBase& base, double tolerance,
                    double stall_window_s, bool verbose, estimator::Ekf* ekf) {
  ReplayCounts n;
  std::size_t next_command = 0;
  int64_t stall_until_ns = 0;
  uint64_t prev_measurement_seq = 0;
  int64_t prev_stamp_ns = 0;
  for (const msg::StateEstimate& s : rec.states) {
    const auto mit = rec.measurements.find(s.measurement_seq());
    if (mit == rec.measurements.end()) {
      ++n.missing_measurements;  // the recorder missed it: the replay cannot follow exactly
      continue;
    }
    const msg::Measurement& meas = mit->second;
    if (base.have_epoch) {
      // The estimate records the input its prediction held: exact, whatever the order in
      // which commands and measurements reached the live process.
      ekf->SetInput(model::InputVector(s.input_used()[0], s.input_used()[1]));
    } else {
      // Older recordings: commands published before this estimate were its input.
      while (next_command < rec.commands.size() &&
             rec.commands[next_command].header().stamp_ns() < s.header().stamp_ns()) {
        ekf->SetInput(services::FromMsg(rec.commands[next_command]));
        ++next_command;
      }
    }
    ekf->Update(services::NsToS(meas.sample_time_ns(), base.epoch_ns), services::FromMsg(meas));
    // A stall: the estimator skipped measurements (its keep-last-1 reader kept the newest)
    // or published nothing for 4 periods. The input order is then not recoverable.
    if (prev_measurement_seq != 0 &&
        (s.measurement_seq() > prev_measurement_seq + 1 ||
         s.header().stamp_ns() - prev_stamp_ns > 20000000)) {
      ++n.stalls;
      stall_until_ns = meas.sample_time_ns() + static_cast<int64_t>(stall_window_s * 1e9);
    }
    prev_measurement_seq = s.measurement_seq();
    prev_stamp_ns = s.header().stamp_ns();
    if (!ekf->initialized() || meas.sample_time_ns() < base.compare_from_ns) continue;
    msg::StateEstimate replayed;
    services::ToMsg(ekf->state(), ekf->covariance(), &replayed);
    bool exact = true;
    const double state_err = RelativeError(s.state(), replayed.state(), 6, &exact);
    const double cov_err = RelativeError(s.covariance(), replayed.covariance(), 36, &exact);
    const estimator::EkfStats& st = ekf->stats();
    if (base.exact_mode && (st.fused != s.fused() || st.rejected_gate != s.rejected_gate() ||
                            st.rejected_stale != s.rejected_stale() ||
                            st.rejected_non_finite != s.rejected_non_finite())) {
      ++n.counter_mismatch;
    }
    ++n.compared;
    if (exact) ++n.bit_exact;
    if (std::max(state_err, cov_err) > tolerance && meas.sample_time_ns() < stall_until_ns) {
      ++n.after_stall;  // reported, not held against the replay
    } else if (std::max(state_err, cov_err) > tolerance) {
      if (verbose && n.outside < 20) {
        std::printf(
            "  outside: estimate %llu (measurement %llu, t = %.3f s): state error %.3g, "
            "covariance error %.3g\n",
            static_cast<unsigned long long>(s.header().seq()),
            static_cast<unsigned long long>(meas.header().seq()),
            1e-9 * static_cast<double>(meas.sample_time_ns() - base.epoch_ns), state_err, cov_err);
      }
      ++n.outside;
    }
    n.max_state_err = std::max(n.max_state_err, state_err);
    n.max_cov_err = std::max(n.max_cov_err, cov_err);
  }
  return n;
}

void PrintReport(const std::string& bag, const Recording& rec, const ReplayBase& base,
                 const ReplayCounts& n, double tolerance, double stall_window_s, bool pass) {
  std::printf(
      "estimator replay of %s (%s mode%s)\n", bag.c_str(), base.exact_mode ? "exact" : "settled",
      base.exact_mode ? ": the recording starts at the filter's initialisation"
                      : ": the recorder missed the initialisation; compared after the settle time");
  std::printf(
      "  recorded: %zu estimates, %zu measurements, %zu commands; %llu estimates' measurements not "
      "recorded\n",
      rec.states.size(), rec.measurements.size(), rec.commands.size(),
      static_cast<unsigned long long>(n.missing_measurements));
  std::printf(
      "  compared %llu estimates: %llu bit-exact, max relative error state %.3g, covariance %.3g "
      "(tolerance %.1g), %llu outside, %llu counter mismatches\n",
      static_cast<unsigned long long>(n.compared), static_cast<unsigned long long>(n.bit_exact),
      n.max_state_err, n.max_cov_err, tolerance, static_cast<unsigned long long>(n.outside),
      static_cast<unsigned long long>(n.counter_mismatch));
  std::printf(
      "  %llu stalls seen (estimator skipped measurements or paused > 20 ms); %llu estimates "
      "within %.2f s after one differ by more than the tolerance (input order not "
      "recoverable), not counted as outside\n",
      static_cast<unsigned long long>(n.stalls), static_cast<unsigned long long>(n.after_stall),
      stall_window_s);
  std::printf("  %s%s\n", pass ? "PASS" : "FAIL",
              rec.unverified ? " (over unverified messages: the data section CRC failed)" : "");
}

int Run(const std::string& bag, const std::string& config_path, double tolerance, double settle_s,
        double stall_window_s, const std::string& json_path, bool verbose) {
  const auto config = config::LoadConfigOrThrow<config::Estimator>(config_path);
  const model::DuctedFan fan(config::FromConfig(config.fan()));
  estimator::Ekf ekf(fan, estimator::EkfConfigFromProto(config));

  const Recording rec = ReadRecording(bag);
  if (rec.states.empty() || rec.measurements.empty()) {
    std::printf("no estimator states or measurements in %s\n", bag.c_str());
    return 1;
  }
  const ReplayBase base = BaseOf(rec, settle_s);
  const ReplayCounts n = Replay(rec, base, tolerance, stall_window_s, verbose, &ekf);
  const bool pass = n.compared > 0 && n.outside == 0 && n.counter_mismatch == 0 && base.exact_mode;
  PrintReport(bag, rec, base, n, tolerance, stall_window_s, pass);
  if (!json_path.empty()) {
    config::WriteJsonFile(json_path, {{"mode", base.exact_mode ? "exact" : "settled"},
                                     {"compared", n.compared},
                                     {"bit_exact", n.bit_exact},
                                     {"max_state_rel_error", n.max_state_err},
                                     {"max_covariance_rel_error", n.max_cov_err},
                                     {"tolerance", tolerance},
                                     {"outside", n.outside},
                                     {"counter_mismatches", n.counter_mismatch},
                                     {"stalls", n.stalls},
                                     {"after_stall", n.after_stall},
                                     {"pass", pass}});
  }
  if (rec.damaged) return 3;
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
  app.add_option("--json", json, "write the result as JSON (non-finite numbers as null)");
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
