// A small camera looking obliquely at the ground, with clear lens distortion, for warp tests.
#pragma once

#include <Eigen/Core>

#include "camera_node/ground_warp.h"

namespace asparagus::camera::testing {

inline CameraCalibration TestCalibration(double eye_x = 0.0, uint32_t version = 0) {
  CameraCalibration c;
  c.camera_id = "cam0";
  c.model.width_px = 640;
  c.model.height_px = 480;
  c.model.fx_px = 480;
  c.model.fy_px = 482;
  c.model.cx_px = 322.5;
  c.model.cy_px = 236.0;
  c.model.distortion = {-0.25, 0.08, 0.001, -0.0015, -0.01};
  c.T_rig_cam = LookAt({eye_x, 0.05, 0.55}, {eye_x + 0.2, 0.0, 0.0});
  c.calibration_version = version;
  return c;
}

inline GroundGrid TestRegion() {
  GroundGrid g;
  g.origin_x_m = -0.6;
  g.origin_y_m = -0.8;
  g.resolution_m_per_px = 0.001;
  g.width_px = 1800;
  g.height_px = 1600;
  return g;
}

// The ground point (rig frame, z = 0) seen at a full-resolution pixel.
inline Eigen::Vector2d GroundPointAt(const CameraCalibration& c, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d ray_rig = c.T_rig_cam.linear() * c.model.Ray(pixel);
  const Eigen::Vector3d eye = c.T_rig_cam.translation();
  const double t = -eye.z() / ray_rig.z();
  return (eye + t * ray_rig).head<2>();
}

}  // namespace asparagus::camera::testing
