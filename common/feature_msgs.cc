#include "common/feature_msgs.h"

#include <cstring>

#include "common/msg_conversions.h"

namespace asparagus {

asparagus_msgs::msg::CalibFeatures ToMsg(const CameraFeatures& f) {
  asparagus_msgs::msg::CalibFeatures m;
  m.header().stamp(ToMsgTime(f.stamp_ns));
  m.header().frame_id(f.camera_id);
  m.camera_id(f.camera_id);
  m.image_width_px(static_cast<uint32_t>(f.image_width_px));
  m.image_height_px(static_cast<uint32_t>(f.image_height_px));
  for (const Keypoint& k : f.keypoints) {
    asparagus_msgs::msg::Keypoint mk;
    mk.x_px(k.x_px);
    mk.y_px(k.y_px);
    mk.size_px(k.size_px);
    mk.angle_rad(k.angle_rad);
    mk.response(k.response);
    m.keypoints().push_back(mk);
  }
  m.descriptor_type("orb");
  m.descriptor_bytes(static_cast<uint32_t>(f.descriptors.cols));
  const cv::Mat d = f.descriptors.isContinuous() ? f.descriptors : f.descriptors.clone();
  m.descriptors().assign(d.datastart, d.dataend);
  return m;
}

CameraFeatures FromMsg(const asparagus_msgs::msg::CalibFeatures& m) {
  CameraFeatures f;
  f.camera_id = m.camera_id();
  f.stamp_ns = FromMsgTime(m.header().stamp());
  f.image_width_px = static_cast<int>(m.image_width_px());
  f.image_height_px = static_cast<int>(m.image_height_px());
  f.keypoints.reserve(m.keypoints().size());
  for (const auto& k : m.keypoints()) f.keypoints.push_back({k.x_px(), k.y_px(), k.size_px(), k.angle_rad(), k.response()});
  f.descriptors = cv::Mat(static_cast<int>(m.keypoints().size()), static_cast<int>(m.descriptor_bytes()), CV_8UC1);
  if (!m.descriptors().empty()) std::memcpy(f.descriptors.data, m.descriptors().data(), m.descriptors().size());
  return f;
}

}  // namespace asparagus
