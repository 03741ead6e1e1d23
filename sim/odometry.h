// The harvester's wheel odometry on the simulated bed (issue 29, "odometry that does not
// flatter"): the rig's true velocity read by a wheel encoder at its own rate, late, with a scale
// error, a bias, white noise and wheel-slip bursts. Pure: the truth and a seed in, samples out.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <utility>
#include <vector>

#include "common/geometry.h"
#include "common/time.h"

namespace asparagus::sim {

struct OdometryModel {
  double rate_hz = 50;              // samples per second (> 0)
  double latency_min_s = 0.005;     // from the sample's stamp to its arrival, uniform in [min, max]
  double latency_max_s = 0.020;
  double noise_m_s = 0.01;          // white noise of each velocity axis, 1 sigma (>= 0)
  // The sigma the messages claim per axis (> 0): an encoder knows its noise, not its scale error
  // or the slip.
  double claimed_sigma_m_s = 0.01;
  double scale_error = 0;           // the encoder reads the speed (1 + scale_error) times too high
  double bias_m_s = 0;              // added to the forward speed
  double slip_bursts_per_s = 0;     // wheel-slip bursts: a Poisson process of this rate
  double slip_min = 0.05, slip_max = 0.20;      // the wheels over-read by this fraction, uniform
  double slip_min_s = 0.2, slip_max_s = 1.0;    // for this long, uniform
  uint64_t seed = 7;
  // Empty when usable, otherwise every problem, one per line.
  std::string Problems() const;
};

struct OdometrySample {
  TimeNs stamp_ns = 0;    // the instant measured
  TimeNs arrival_ns = 0;  // when it reaches the consumers: stamp + latency
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();  // rig frame, as measured
  double yaw_rate_rad_s = 0;
  double velocity_variance = 0;  // what the encoder claims per axis: claimed_sigma_m_s^2
  bool slipping = false;  // within a slip burst (truth, for tests)
};

// The samples of a drive whose true rig poses are `T_field_rig` at increasing stamps (at least two),
// from the first stamp to the last. Throws std::invalid_argument for an unusable model or drive.
std::vector<OdometrySample> SimulateOdometry(const std::vector<std::pair<TimeNs, Pose3>>& T_field_rig,
                                             const OdometryModel& model);

}  // namespace asparagus::sim
