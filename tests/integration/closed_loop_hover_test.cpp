// In-process closed loop, the DDS-free core of the multi-process demo:
//   Simulator (1 kHz RK4, actuator lag, encoder noise) -> 200 Hz measurement -> Ekf
//   -> TwoDofController (hover reference at the origin) -> command -> Simulator.
// Acceptance: from a 1 m horizontal offset, |x| < 5 cm and |theta - pi/2| < 1 deg after
// 10 s, with every command inside the actuator limits.
#include <gtest/gtest.h>

#include <cmath>

#include "harrier/estimator/ekf.hpp"
#include "harrier/io_bridge/simulator.hpp"
#include "harrier/model/angle.hpp"
#include "harrier/model/ducted_fan.hpp"
#include "harrier/tracker/controller.hpp"

namespace harrier {
namespace {

using model::kPi;
constexpr double kControlPeriodS = 0.005;  // 200 Hz measurement / command

struct LoopResult {
  model::StateVector final_truth;
  double max_abs_x_after_10s = 0.0;
  bool inputs_within_limits = true;
};

LoopResult RunHoverLoop(const io_bridge::SimConfig& sim_config, double duration_s) {
  io_bridge::Simulator sim(sim_config);
  const model::DuctedFan fan(sim_config.fan);
  estimator::EkfConfig ekf_config;
  ekf_config.u_min = sim_config.u_min;
  ekf_config.u_max = sim_config.u_max;
  estimator::Ekf ekf(fan, ekf_config);
  tracker::TrackerConfig tracker_config;
  tracker_config.u_min = sim_config.u_min;
  tracker_config.u_max = sim_config.u_max;
  const tracker::TwoDofController ctrl(fan, tracker_config);
  const tracker::Reference ref = ctrl.HoverReference(0.0, 0.0);

  LoopResult result;
  const int steps = static_cast<int>(std::lround(duration_s / kControlPeriodS));
  for (int k = 0; k < steps; ++k) {
    ekf.Update(sim.time_s(), sim.Measure());
    const model::InputVector u =
        ekf.initialized() ? ctrl.Compute(ekf.state(), ref) : ctrl.Compute(ref.x_d, ref);
    for (int i = 0; i < model::kInputDim; ++i) {
      if (u(i) < sim_config.u_min(i) || u(i) > sim_config.u_max(i))
        result.inputs_within_limits = false;
    }
    sim.SetCommand(u);
    ekf.SetInput(u);
    sim.Step(kControlPeriodS);
    for (int i = 0; i < model::kInputDim; ++i) {
      if (sim.applied()(i) < sim_config.u_min(i) - 1e-12 ||
          sim.applied()(i) > sim_config.u_max(i) + 1e-12)
        result.inputs_within_limits = false;
    }
    if (sim.time_s() >= 10.0 - 1e-9) {
      result.max_abs_x_after_10s =
          std::max(result.max_abs_x_after_10s, std::abs(sim.truth()(model::kX)));
    }
  }
  result.final_truth = sim.truth();
  return result;
}

TEST(ClosedLoopHoverTest, OneMetreOffsetConvergesWithinTenSeconds) {
  // Given the default plant 1 m to the side of the hover reference at the origin
  io_bridge::SimConfig config;
  config.seed = 2024;
  config.initial_state = model::DuctedFan::HoverState(1.0, 0.0);
  // When the loop runs 10 s
  const LoopResult r = RunHoverLoop(config, 10.0);
  // Then x and theta are at the reference and no command left the limits
  const double x_err = std::abs(r.final_truth(model::kX));
  const double theta_err_deg = std::abs(r.final_truth(model::kTheta) - kPi / 2) * 180.0 / kPi;
  RecordProperty("final_abs_x_m", std::to_string(x_err));
  RecordProperty("final_theta_err_deg", std::to_string(theta_err_deg));
  std::printf("final |x| = %.6f m, |z| = %.6f m, |theta - pi/2| = %.4f deg\n", x_err,
              std::abs(r.final_truth(model::kZ)), theta_err_deg);
  EXPECT_LT(x_err, 0.05);
  EXPECT_LT(theta_err_deg, 1.0);
  EXPECT_TRUE(r.inputs_within_limits);
}

TEST(ClosedLoopHoverTest, StaysWithinToleranceAfterConvergence) {
  // Given the same start and a longer run, the 5 cm band holds from 10 s to 15 s
  io_bridge::SimConfig config;
  config.seed = 99;
  config.initial_state = model::DuctedFan::HoverState(1.0, 0.0);
  const LoopResult r = RunHoverLoop(config, 15.0);
  std::printf("max |x| over [10 s, 15 s] = %.6f m\n", r.max_abs_x_after_10s);
  EXPECT_LT(r.max_abs_x_after_10s, 0.05);
  EXPECT_TRUE(r.inputs_within_limits);
}

}  // namespace
}  // namespace harrier
