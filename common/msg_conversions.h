// Conversions between message types and the project's geometry and time types.
#pragma once

#include "builtin_interfaces/msg/Time.h"
#include "common/geometry.h"
#include "common/time.h"
#include "asparagus_msgs/msg/CameraCalibration.h"
#include "geometry_msgs/msg/Point.h"
#include "geometry_msgs/msg/Pose.h"

namespace asparagus {

builtin_interfaces::msg::Time ToMsgTime(TimeNs t);
TimeNs FromMsgTime(const builtin_interfaces::msg::Time& t);
geometry_msgs::msg::Pose ToMsgPose(const Pose3& T);
Pose3 FromMsgPose(const geometry_msgs::msg::Pose& pose);
geometry_msgs::msg::Point ToMsgPoint(const Eigen::Vector3d& p);
Eigen::Vector3d FromMsgPoint(const geometry_msgs::msg::Point& p);
// The camera model of a calibration message; throws std::invalid_argument on a non-positive or
// non-finite focal length or size, naming the camera.
CameraModel ToCameraModel(const asparagus_msgs::msg::CameraCalibration& c);

}  // namespace asparagus
