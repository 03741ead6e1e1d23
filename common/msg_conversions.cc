#include "common/msg_conversions.h"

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

}  // namespace asparagus
