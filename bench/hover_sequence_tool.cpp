// Writes or checks the stored 6 m hover sequences the benchmarks time (hover_sequence.hpp).
//   harrier_hover_sequence --out FILE    fly every sizing's closed loop with the current
//                                        planner and write the CSV (regenerate after a
//                                        model or problem change, not after a solver change)
//   harrier_hover_sequence --check FILE  read every sizing back and check its shape
// Exit 0 on success, 1 on a bad or missing file, 2 on bad usage.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "hover_sequence.hpp"

namespace {

using harrier::planner::HoverMpcConfig;
namespace bench = harrier::planner::bench;

int Write(const char* path) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) {
    std::fprintf(stderr, "harrier_hover_sequence: cannot write %s: %s\n", path, std::strerror(errno));
    return 1;
  }
  std::fprintf(f, "%s\n", bench::kSequenceHeader);
  for (const HoverMpcConfig& cfg : bench::StoredSizings()) {
    bench::WriteHoverSequence(f, bench::SequenceKey(cfg), bench::HoverSequence(cfg, bench::kSequenceLength));
    std::printf("%s: %d states\n", bench::SequenceKey(cfg).c_str(), bench::kSequenceLength);
  }
  if (std::fclose(f) != 0) {
    std::fprintf(stderr, "harrier_hover_sequence: cannot write %s: %s\n", path, std::strerror(errno));
    return 1;
  }
  return 0;
}

// Every sizing present, 40 states, 50 ms apart, starting at rest in hover 6 m from the target
// with the hover input.
int Check(const char* path) {
  for (const HoverMpcConfig& cfg : bench::StoredSizings()) {
    const std::string key = bench::SequenceKey(cfg);
    std::string error;
    const std::vector<bench::Sample> seq = bench::LoadHoverSequence(path, key, &error);
    std::string what = error;
    if (what.empty() && seq.size() != static_cast<size_t>(bench::kSequenceLength)) {
      what = std::to_string(seq.size()) + " states, expected " + std::to_string(bench::kSequenceLength);
    }
    for (size_t k = 0; what.empty() && k < seq.size(); ++k) {
      if (std::abs(seq[k].t - 0.05 * k) > 1e-9) what = "state " + std::to_string(k) + " is not at t = 0.05 k";
    }
    const harrier::model::DuctedFan plant(cfg.params);
    if (what.empty() && ((seq[0].x - bench::Hover(-6.0)).norm() > 1e-12 ||
                         (seq[0].u - plant.HoverInput()).norm() > 1e-12)) {
      what = "state 0 is not hover at x = -6 m with the hover input";
    }
    if (!what.empty()) {
      std::fprintf(stderr, "harrier_hover_sequence: %s: %s\n", key.c_str(), what.c_str());
      return 1;
    }
    std::printf("%s: %zu states, final x %.3f m\n", key.c_str(), seq.size(), seq.back().x(0));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  constexpr char kUsage[] = "usage: harrier_hover_sequence --out FILE | --check FILE";
  CLI::App app{"Writes or checks the stored 6 m hover sequences the benchmarks time."};
  std::string out_path;
  std::string check_path;
  CLI::Option* out = app.add_option("--out", out_path,
                                    "fly every sizing's closed loop with the current planner and "
                                    "write the CSV");
  CLI::Option* check =
      app.add_option("--check", check_path, "read every sizing back and check its shape");
  out->excludes(check);
  app.require_option(1);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "harrier_hover_sequence: %s\n%s\n", e.what(), kUsage);
    return 2;
  }
  return *out ? Write(out_path.c_str()) : Check(check_path.c_str());
}
