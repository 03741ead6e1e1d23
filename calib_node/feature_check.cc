#include "calib_node/feature_check.h"

#include <cmath>

namespace asparagus::calib {
namespace {

std::string Who(const std::string& camera_id) { return "camera '" + camera_id + "': "; }

std::string CheckKeypoints(const CameraFeatures& f, const CameraModel& model) {
  for (size_t k = 0; k < f.keypoints.size(); ++k) {
    const Keypoint& p = f.keypoints[k];
    const bool finite = std::isfinite(p.x_px) && std::isfinite(p.y_px) && std::isfinite(p.size_px) &&
                        std::isfinite(p.angle_rad) && std::isfinite(p.response);
    const bool inside = p.x_px >= -0.5f && p.y_px >= -0.5f && p.x_px <= model.width_px - 0.5f &&
                        p.y_px <= model.height_px - 0.5f;
    if (!finite || !inside) {
      return Who(f.camera_id) + "keypoint " + std::to_string(k) + " at (" + std::to_string(p.x_px) + ", " +
             std::to_string(p.y_px) + ") is " + (finite ? "outside the image" : "not finite");
    }
  }
  return "";
}

}  // namespace

std::string CheckEncoding(const std::string& camera_id, const DescriptorEncoding& e, const RigCameras& cameras) {
  if (cameras.Index(camera_id) < 0) return "unknown camera '" + camera_id + "'";
  if (e.type != "orb" || e.bytes != 32) {
    return Who(camera_id) + "descriptors '" + e.type + "' of " + std::to_string(e.bytes) + " bytes (need 'orb' of 32)";
  }
  if (e.data_bytes != e.keypoints * e.bytes) {
    return Who(camera_id) + std::to_string(e.keypoints) + " keypoints but " + std::to_string(e.data_bytes) +
           " descriptor bytes (need " + std::to_string(e.keypoints * e.bytes) + ")";
  }
  return "";
}

std::string CheckFeatures(const CameraFeatures& f, const RigCameras& cameras) {
  const int c = cameras.Index(f.camera_id);
  if (c < 0) return "unknown camera '" + f.camera_id + "'";
  if (f.descriptors.rows != static_cast<int>(f.keypoints.size()) ||
      (f.descriptors.rows > 0 && (f.descriptors.cols != 32 || f.descriptors.type() != CV_8UC1))) {
    return Who(f.camera_id) + std::to_string(f.keypoints.size()) + " keypoints but descriptors of " +
           std::to_string(f.descriptors.rows) + "x" + std::to_string(f.descriptors.cols) + " (need 32-byte ORB rows)";
  }
  const CameraModel& model = cameras.models[static_cast<size_t>(c)];
  if (f.image_width_px != model.width_px || f.image_height_px != model.height_px) {
    return Who(f.camera_id) + "image " + std::to_string(f.image_width_px) + "x" + std::to_string(f.image_height_px) +
           " differs from the rig config's " + std::to_string(model.width_px) + "x" + std::to_string(model.height_px);
  }
  return CheckKeypoints(f, model);
}

}  // namespace asparagus::calib
