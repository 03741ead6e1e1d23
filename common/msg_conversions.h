// Conversions between message types and the project's geometry and time types.
#pragma once

#include "builtin_interfaces/msg/Time.h"
#include "common/geometry.h"
#include "common/time.h"
#include "geometry_msgs/msg/Point.h"
#include "geometry_msgs/msg/Pose.h"

namespace asparagus {

builtin_interfaces::msg::Time ToMsgTime(TimeNs t);
TimeNs FromMsgTime(const builtin_interfaces::msg::Time& t);
geometry_msgs::msg::Pose ToMsgPose(const Pose3& T);
Pose3 FromMsgPose(const geometry_msgs::msg::Pose& pose);
geometry_msgs::msg::Point ToMsgPoint(const Eigen::Vector3d& p);
Eigen::Vector3d FromMsgPoint(const geometry_msgs::msg::Point& p);

}  // namespace asparagus
