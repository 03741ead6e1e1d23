// The vehicle's odometry, one of the system's contracts (rt/asparagus/odometry,
// geometry_msgs/TwistWithCovarianceStamped): the rig's planar velocity as the wheel encoders measure
// it. The vehicle (on the simulated bed sim_odometry) sends it, tracker_node fuses it with the
// ground's flow; common/contract_msgs.h converts it.
#pragma once

#include <Eigen/Core>

#include "common/time.h"

namespace asparagus {

struct Odometry {
  TimeNs stamp_ns = 0;  // the instant measured (not a trigger instant)
  // The rig's velocity over the ground, rig frame (x along travel), m/s, and its covariance, rig
  // axes, (m/s)^2.
  Eigen::Vector2d velocity_rig_m_s = Eigen::Vector2d::Zero();
  Eigen::Matrix2d velocity_covariance_m2_s2 = Eigen::Matrix2d::Identity() * 1e-4;
  // The yaw rate about the rig's z axis, rad/s, and its variance, (rad/s)^2.
  double yaw_rate_rad_s = 0;
  double yaw_rate_variance_rad2_s2 = 0;
};

}  // namespace asparagus
