#include "sim/odometry.h"

#include <gtest/gtest.h>

#include <cmath>

namespace asparagus::sim {
namespace {

// The rig driving along x at `speed` m/s for `seconds`, a pose per 55 Hz trigger.
std::vector<std::pair<TimeNs, Pose3>> Drive(double speed, double seconds) {
  std::vector<std::pair<TimeNs, Pose3>> poses;
  for (int k = 0; k <= static_cast<int>(seconds * 55); ++k) {
    Pose3 T = Pose3::Identity();
    T.translation().x() = speed * k / 55.0;
    poses.emplace_back(1'000'000'000 + TimeNs{k} * 18'181'818, T);
  }
  return poses;
}

TEST(OdometryTest, SamplesComeAtTheModelsRateLateByTheLatencyRange) {
  OdometryModel m;
  m.noise_m_s = 0;
  const auto samples = SimulateOdometry(Drive(1.5, 2), m);
  ASSERT_EQ(samples.size(), 100u);  // 2 s at 50 Hz, the first at the first pose
  for (size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(samples[i].stamp_ns, 1'000'000'000 + static_cast<TimeNs>(i) * 20'000'000);
    const TimeNs late = samples[i].arrival_ns - samples[i].stamp_ns;
    EXPECT_GE(late, 5'000'000);
    EXPECT_LE(late, 20'000'000);
    EXPECT_NEAR(samples[i].velocity_m_s.x(), 1.5, 1e-6);
    EXPECT_NEAR(samples[i].velocity_m_s.y(), 0, 1e-9);
  }
}

TEST(OdometryTest, ScaleErrorBiasAndNoiseAreWhatTheModelSays) {
  OdometryModel m;
  m.scale_error = 0.02;
  m.bias_m_s = 0.01;
  m.noise_m_s = 0.01;
  const auto samples = SimulateOdometry(Drive(2.0, 20), m);
  double sum = 0, sq = 0;
  for (const auto& s : samples) sum += s.velocity_m_s.x();
  const double mean = sum / samples.size();
  for (const auto& s : samples) sq += (s.velocity_m_s.x() - mean) * (s.velocity_m_s.x() - mean);
  EXPECT_NEAR(mean, 2.0 * 1.02 + 0.01, 0.002);
  EXPECT_NEAR(std::sqrt(sq / samples.size()), 0.01, 0.001);
  EXPECT_DOUBLE_EQ(samples[0].velocity_variance, 1e-4) << "the claimed sigma, not the error";
}

TEST(OdometryTest, SlipBurstsOverReadForTheirDuration) {
  OdometryModel m;
  m.noise_m_s = 0;
  m.slip_bursts_per_s = 0.5;
  const auto samples = SimulateOdometry(Drive(1.0, 60), m);
  int slipping = 0, bursts = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto& s = samples[i];
    if (s.slipping) {
      ++slipping;
      EXPECT_GE(s.velocity_m_s.x(), 1.05 - 1e-6);
      EXPECT_LE(s.velocity_m_s.x(), 1.20 + 1e-6);
      if (i == 0 || !samples[i - 1].slipping) ++bursts;
    } else {
      EXPECT_NEAR(s.velocity_m_s.x(), 1.0, 1e-6);
    }
  }
  // 0.5 bursts per second of 0.2-1 s each: about 30 bursts and 30 % of the time over a minute.
  EXPECT_GT(bursts, 15);
  EXPECT_LT(bursts, 45);
  EXPECT_GT(slipping, 0.1 * samples.size());
  EXPECT_LT(slipping, 0.4 * samples.size());
  // Seeded: the same again.
  EXPECT_EQ(SimulateOdometry(Drive(1.0, 60), m).back().arrival_ns, samples.back().arrival_ns);
}

TEST(OdometryTest, UnusableModelsAreNamed) {
  OdometryModel m;
  m.rate_hz = 0;
  m.latency_min_s = 0.03;
  try {
    SimulateOdometry(Drive(1, 1), m);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate_hz"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("latency"), std::string::npos);
  }
  EXPECT_THROW(SimulateOdometry(Drive(1, 0), OdometryModel{}), std::invalid_argument);
}

}  // namespace
}  // namespace asparagus::sim
