#include "common/msg_conversions.h"

#include <cmath>
#include <stdexcept>

namespace asparagus {

builtin_interfaces::msg::Time ToMsgTime(TimeNs t) {
  builtin_interfaces::msg::Time m;
  TimeNs sec = t / kNsPerSecond;
  TimeNs nsec = t % kNsPerSecond;
  if (nsec < 0) {  // floor division, so nanosec stays in 0..999999999 as ROS 2 requires
    nsec += kNsPerSecond;
    sec -= 1;
  }
  m.sec(static_cast<int32_t>(sec));
  m.nanosec(static_cast<uint32_t>(nsec));
  return m;
}

TimeNs FromMsgTime(const builtin_interfaces::msg::Time& t) {
  return static_cast<TimeNs>(t.sec()) * kNsPerSecond + t.nanosec();
}

geometry_msgs::msg::Pose ToMsgPose(const Pose3& T) {
  geometry_msgs::msg::Pose p;
  p.position().x(T.translation().x());
  p.position().y(T.translation().y());
  p.position().z(T.translation().z());
  const Eigen::Quaterniond q(T.linear());
  p.orientation().x(q.x());
  p.orientation().y(q.y());
  p.orientation().z(q.z());
  p.orientation().w(q.w());
  return p;
}

Pose3 FromMsgPose(const geometry_msgs::msg::Pose& p) {
  Pose3 T = Pose3::Identity();
  T.linear() = Eigen::Quaterniond(p.orientation().w(), p.orientation().x(), p.orientation().y(),
                                  p.orientation().z())
                   .normalized()
                   .toRotationMatrix();
  T.translation() << p.position().x(), p.position().y(), p.position().z();
  return T;
}

geometry_msgs::msg::Point ToMsgPoint(const Eigen::Vector3d& p) {
  geometry_msgs::msg::Point m;
  m.x(p.x());
  m.y(p.y());
  m.z(p.z());
  return m;
}

Eigen::Vector3d FromMsgPoint(const geometry_msgs::msg::Point& p) { return {p.x(), p.y(), p.z()}; }

CameraModel ToCameraModel(const asparagus_msgs::msg::CameraCalibration& c) {
  const bool finite = std::isfinite(c.fx_px()) && std::isfinite(c.fy_px()) && std::isfinite(c.cx_px()) &&
                      std::isfinite(c.cy_px());
  if (!finite || c.fx_px() <= 0 || c.fy_px() <= 0 || c.width_px() == 0 || c.height_px() == 0) {
    throw std::invalid_argument("calibration of camera '" + c.camera_id() + "' has a bad focal length or size");
  }
  CameraModel m;
  m.width_px = static_cast<int>(c.width_px());
  m.height_px = static_cast<int>(c.height_px());
  m.fx_px = c.fx_px();
  m.fy_px = c.fy_px();
  m.cx_px = c.cx_px();
  m.cy_px = c.cy_px();
  for (int i = 0; i < 5; ++i) {
    if (!std::isfinite(c.distortion()[i])) {
      throw std::invalid_argument("calibration of camera '" + c.camera_id() + "' has a non-finite distortion");
    }
    m.distortion[i] = c.distortion()[i];
  }
  return m;
}

}  // namespace asparagus
