#include "harrier/estimator/ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "harrier/model/angle.hpp"
#include "harrier/model/integrator.hpp"

namespace harrier::estimator {
namespace {

using model::InputVector;
using model::PositionVector;
using model::StateVector;

using model::kPi;

// Smooth, persistently exciting input around hover [N].
InputVector InputAt(const model::DuctedFan& fan, double t) {
  return fan.HoverInput() + InputVector(0.6 * std::sin(1.3 * t), 0.15 * std::sin(2.1 * t + 0.4));
}

// Truth trajectory: the fan integrated at 1 kHz with the known input; measured at 200 Hz.
class EkfSimTest : public ::testing::Test {
 protected:
  model::DuctedFan fan_;
  EkfConfig config_;
  std::mt19937_64 rng_{7};
  std::normal_distribution<double> normal_{0.0, 1.0};

  PositionVector Measure(const StateVector& q) {
    return q.head<3>() + Eigen::Vector3d(config_.position_sigma_m * normal_(rng_),
                                         config_.position_sigma_m * normal_(rng_),
                                         config_.theta_sigma_rad * normal_(rng_));
  }
};

TEST_F(EkfSimTest, ConvergesOnNoisyData) {
  // Given a filter initialised from the first measurement with zero velocity while the
  // truth moves at 0.3 m/s
  Ekf ekf(fan_, config_);
  StateVector q = model::DuctedFan::HoverState(0.2, -0.1);
  q(model::kXDot) = 0.3;
  q(model::kZDot) = -0.1;
  ASSERT_TRUE(ekf.Initialize(Measure(q), 0.0));
  double t = 0.0;
  double nees_sum = 0.0;
  int nees_count = 0;
  double vel_sq_sum = 0.0;
  double rate_sq_sum = 0.0;
  // When running 6 s of 200 Hz measurements
  for (int k = 1; k <= 1200; ++k) {
    const InputVector u = InputAt(fan_, t);
    ASSERT_TRUE(ekf.SetInput(u));
    for (int i = 0; i < 5; ++i) {
      q = model::Rk4Step(fan_, q, u, 1e-3);
      t += 1e-3;
    }
    t = k * 0.005;
    const MeasurementStatus status = ekf.Update(t, Measure(q));
    EXPECT_TRUE(status == MeasurementStatus::kFused || status == MeasurementStatus::kRejectedGate)
        << "k = " << k;
    if (t > 2.0) {
      StateVector e = ekf.state() - q;
      e(model::kTheta) = std::remainder(e(model::kTheta), 2.0 * kPi);
      nees_sum += e.dot(ekf.covariance().inverse() * e);
      vel_sq_sum += e.segment<2>(model::kXDot).squaredNorm();
      rate_sq_sum += e(model::kThetaDot) * e(model::kThetaDot);
      ++nees_count;
    }
  }
  // Then after 2 s the velocity error is small (RMS over [2 s, 6 s]) and the 0.3 m/s initial
  // error is gone. (This truth has no process noise, so the filter is conservative here: its
  // consistency is NeesIsWithinTheChiSquareInterval's.)
  const StateVector err = ekf.state() - q;
  EXPECT_LT(err.head<2>().norm(), 3e-3);
  const double vel_rms = std::sqrt(vel_sq_sum / nees_count);
  const double rate_rms = std::sqrt(rate_sq_sum / nees_count);
  std::printf("velocity RMS %.4f m/s, rate RMS %.4f rad/s, mean NEES %.2f\n", vel_rms, rate_rms,
              nees_sum / nees_count);
  EXPECT_LT(vel_rms, 0.05);
  EXPECT_LT(rate_rms, 0.15);
  const double mean_nees = nees_sum / nees_count;
  // A 99.9 % gate on a consistent filter drops ~1 good sample in 1000.
  EXPECT_LE(ekf.stats().rejected_gate, 5u);
  EXPECT_EQ(ekf.stats().fused + ekf.stats().rejected_gate, 1200u);
  RecordProperty("mean_nees", std::to_string(mean_nees));
}

// The chi-square quantile by the Wilson-Hilferty approximation (relative error < 1e-3 for
// hundreds of degrees of freedom).
double ChiSquareQuantile(double dof, double z) {
  const double a = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

TEST_F(EkfSimTest, NeesIsWithinTheChiSquareInterval) {
  // Given M independent runs whose truth has exactly the filter's process noise (white
  // accelerations of the configured PSDs) and measurement noise
  constexpr int kRuns = 200;
  constexpr double kDt = 1e-3;
  const double psd[3] = {config_.linear_accel_psd_m2_s3, config_.linear_accel_psd_m2_s3,
                         config_.angular_accel_psd_rad2_s3};
  const int check_steps[] = {400, 800, 1200};  // t = 2, 4, 6 s (200 Hz updates)
  double nees_sum[3] = {0.0, 0.0, 0.0};
  for (int run = 0; run < kRuns; ++run) {
    rng_.seed(1000 + run);
    Ekf ekf(fan_, config_);
    StateVector q = model::DuctedFan::HoverState(0.0, 0.0);
    for (int i = model::kXDot; i <= model::kThetaDot; ++i) q(i) = 0.05 * normal_(rng_);
    ASSERT_TRUE(ekf.Initialize(Measure(q), 0.0));
    double t = 0.0;
    int check = 0;
    for (int k = 1; k <= check_steps[2]; ++k) {
      const InputVector u = InputAt(fan_, t);
      ASSERT_TRUE(ekf.SetInput(u));
      for (int i = 0; i < 5; ++i) {
        q = model::Rk4Step(fan_, q, u, kDt);
        for (int j = 0; j < 3; ++j) {
          // A white acceleration held over the step: covariance psd dt per unit time.
          const double a = std::sqrt(psd[j] / kDt) * normal_(rng_);
          q(j) += 0.5 * a * kDt * kDt;
          q(j + 3) += a * kDt;
        }
      }
      t = k * 0.005;
      ekf.Update(t, Measure(q));
      if (k == check_steps[check]) {
        StateVector e = ekf.state() - q;
        e(model::kTheta) = std::remainder(e(model::kTheta), 2.0 * kPi);
        nees_sum[check++] += e.dot(ekf.covariance().inverse() * e);
      }
    }
  }
  // Then at each check time the NEES summed over the runs lies in the 99 % interval of
  // chi-square with 6 M degrees of freedom ([5.39, 6.65] for the mean): a filter 2x over- or
  // under-confident (mean NEES 12 or 3) is far outside it.
  const double dof = 6.0 * kRuns;
  const double lo = ChiSquareQuantile(dof, -2.5758), hi = ChiSquareQuantile(dof, 2.5758);
  for (int c = 0; c < 3; ++c) {
    std::printf("t = %.0f s: mean NEES %.3f, 99 %% interval [%.3f, %.3f]\n",
                check_steps[c] * 0.005, nees_sum[c] / kRuns, lo / kRuns, hi / kRuns);
    EXPECT_GT(nees_sum[c], lo) << "t = " << check_steps[c] * 0.005 << " s: under-confident (P too large)";
    EXPECT_LT(nees_sum[c], hi) << "t = " << check_steps[c] * 0.005 << " s: over-confident (P too small)";
  }
}

TEST_F(EkfSimTest, NanMeasurementRejectedAndStateUnchanged) {
  Ekf ekf(fan_, config_);
  ASSERT_TRUE(ekf.Initialize(PositionVector(0.0, 0.0, kPi / 2), 0.0));
  ASSERT_EQ(ekf.Update(0.005, PositionVector(0.0, 0.0, kPi / 2)), MeasurementStatus::kFused);
  const StateVector x = ekf.state();
  const model::StateMatrix P = ekf.covariance();
  const double t = ekf.time();
  EXPECT_EQ(ekf.Update(0.010, PositionVector(std::nan(""), 0.0, kPi / 2)),
            MeasurementStatus::kRejectedNonFinite);
  EXPECT_EQ(ekf.Update(std::nan(""), PositionVector(0.0, 0.0, kPi / 2)),
            MeasurementStatus::kRejectedNonFinite);
  EXPECT_EQ(ekf.state(), x);
  EXPECT_EQ(ekf.covariance(), P);
  EXPECT_EQ(ekf.time(), t);
  EXPECT_EQ(ekf.stats().rejected_non_finite, 2u);
  EXPECT_EQ(ekf.stats().fused, 1u);
}

TEST_F(EkfSimTest, OutlierRejectedByGate) {
  // Given a converged filter at hover
  Ekf ekf(fan_, config_);
  const StateVector hover = model::DuctedFan::HoverState(0, 0);
  ASSERT_TRUE(ekf.Initialize(Measure(hover), 0.0));
  for (int k = 1; k <= 400; ++k) ekf.Update(k * 0.005, Measure(hover));
  ASSERT_EQ(ekf.stats().rejected_gate, 0u);
  // When a 0.5 m outlier arrives
  PositionVector outlier = Measure(hover);
  outlier(0) += 0.5;
  const MeasurementStatus status = ekf.Update(401 * 0.005, outlier);
  // Then it is gated out, counted, and the prediction is kept (time advanced)
  EXPECT_EQ(status, MeasurementStatus::kRejectedGate);
  EXPECT_EQ(ekf.stats().rejected_gate, 1u);
  EXPECT_GT(ekf.last_nis(), config_.gate_chi2);
  EXPECT_LT(std::abs(ekf.state()(model::kX)), 0.01);
  EXPECT_DOUBLE_EQ(ekf.time(), 401 * 0.005);
  // And the next good sample is fused again
  EXPECT_EQ(ekf.Update(402 * 0.005, Measure(hover)), MeasurementStatus::kFused);
}

TEST_F(EkfSimTest, StaleTimestampRejected) {
  Ekf ekf(fan_, config_);
  ASSERT_TRUE(ekf.Initialize(PositionVector(0.0, 0.0, kPi / 2), 1.0));
  ASSERT_EQ(ekf.Update(1.005, PositionVector(0.0, 0.0, kPi / 2)), MeasurementStatus::kFused);
  const StateVector x = ekf.state();
  EXPECT_EQ(ekf.Update(1.002, PositionVector(0.0, 0.0, kPi / 2)),
            MeasurementStatus::kRejectedStale);
  EXPECT_EQ(ekf.stats().rejected_stale, 1u);
  EXPECT_EQ(ekf.state(), x);
  EXPECT_DOUBLE_EQ(ekf.time(), 1.005);
}

TEST_F(EkfSimTest, FirstMeasurementInitialisesAndGapReinitialises) {
  Ekf ekf(fan_, config_);
  EXPECT_FALSE(ekf.initialized());
  EXPECT_EQ(ekf.Update(0.0, PositionVector(0.1, 0.2, kPi / 2)), MeasurementStatus::kInitialized);
  EXPECT_TRUE(ekf.initialized());
  EXPECT_DOUBLE_EQ(ekf.state()(model::kX), 0.1);
  EXPECT_EQ(ekf.Update(0.0 + config_.max_gap_s + 0.5, PositionVector(0.3, 0.2, kPi / 2)),
            MeasurementStatus::kInitialized);
  EXPECT_DOUBLE_EQ(ekf.state()(model::kX), 0.3);
  EXPECT_EQ(ekf.stats().initialized, 2u);
}

TEST_F(EkfSimTest, DivergedFilterResetsAfterConsecutiveRejections) {
  // Given a filter converged at rest
  Ekf ekf(fan_, config_);
  const StateVector hover = model::DuctedFan::HoverState(0, 0);
  ASSERT_TRUE(ekf.Initialize(Measure(hover), 0.0));
  int k = 1;
  for (; k <= 200; ++k) ekf.Update(k * 0.005, Measure(hover));
  // When the measured position jumps 0.3 m for good (an encoder slip: every sample gated)
  const StateVector moved = model::DuctedFan::HoverState(0.3, 0.0);
  MeasurementStatus status = MeasurementStatus::kFused;
  for (int i = 0; i <= config_.max_consecutive_rejections; ++i, ++k) {
    status = ekf.Update(k * 0.005, Measure(moved));
  }
  // Then the filter resets on the sample after max_consecutive_rejections rejections, at
  // the new position with the differenced (near zero) velocity, and fuses again
  EXPECT_EQ(status, MeasurementStatus::kInitialized);
  EXPECT_EQ(ekf.stats().initialized, 1u);
  EXPECT_EQ(ekf.stats().rejected_gate,
            static_cast<std::uint64_t>(config_.max_consecutive_rejections));
  EXPECT_NEAR(ekf.state()(model::kX), 0.3, 0.01);
  EXPECT_LT(ekf.state().tail<3>().norm(), 1.0);
  EXPECT_EQ(ekf.Update(k * 0.005, Measure(moved)), MeasurementStatus::kFused);
}

TEST_F(EkfSimTest, AngleInnovationWraps) {
  // Given a filter at theta just below pi and a measurement just above -pi (same angle)
  Ekf ekf(fan_, config_);
  ASSERT_TRUE(ekf.Initialize(PositionVector(0.0, 0.0, kPi - 0.001), 0.0));
  const MeasurementStatus status = ekf.Update(0.0, PositionVector(0.0, 0.0, -kPi + 0.001));
  // Then the 2 mrad innovation is fused, not a 2 pi one gated
  EXPECT_EQ(status, MeasurementStatus::kFused);
  EXPECT_LT(ekf.last_nis(), 5.0);
  EXPECT_GT(std::abs(ekf.state()(model::kTheta)), kPi - 0.002);
}

TEST_F(EkfSimTest, InputClampedAndNonFiniteIgnored) {
  Ekf ekf(fan_, config_);
  EXPECT_TRUE(ekf.SetInput(InputVector(50.0, -10.0)));
  EXPECT_EQ(ekf.input(), InputVector(config_.u_max(0), config_.u_min(1)));
  EXPECT_FALSE(ekf.SetInput(InputVector(std::nan(""), 0.0)));
  EXPECT_EQ(ekf.input(), InputVector(config_.u_max(0), config_.u_min(1)));
}

TEST(EkfConfigTest, BadConfigThrowsWithFieldName) {
  const model::DuctedFan fan;
  EkfConfig config;
  EXPECT_EQ(config.Validate(), "");
  config.position_sigma_m = -0.001;
  try {
    Ekf ekf(fan, config);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Ekf(): position_sigma_m = -0.001"), std::string::npos)
        << e.what();
  }
  config = EkfConfig{};
  config.gate_chi2 = std::nan("");
  EXPECT_NE(config.Validate().find("gate_chi2"), std::string::npos);
  config = EkfConfig{};
  config.u_max(1) = -5.0;
  EXPECT_NE(config.Validate().find("u_max[1]"), std::string::npos);
}

}  // namespace
}  // namespace harrier::estimator
