// The rig calibration, one of the system's contracts (rt/asparagus/calibration,
// RigCalibration.idl): every camera's intrinsics and pose in the rig frame and the ground plane, from
// calib_node's solves. calib_node makes it, camera_node warps with its camera's, fusion_node accepts
// the tiles of its version; common/contract_msgs.h converts it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "common/time.h"

namespace asparagus {

// One camera's calibration, as camera_node's ground warp uses it.
struct CameraCalibration {
  std::string camera_id;
  CameraModel model;  // full-resolution pixels of the raw frame
  // The camera's pose in the rig frame (maps camera-frame points, OpenCV axes, into the rig frame,
  // whose z = 0 is the ground).
  Pose3 T_rig_cam = Pose3::Identity();
  // 0: the nominal calibration of the rig config; otherwise the RigCalibration's version.
  uint32_t calibration_version = 0;
  // RMS reprojection error of this camera's observations in the solve, pixels (0: not solved).
  double reprojection_rms_px = 0;
};

// The ground plane z = a x + b y + c_m of the rig frame (x, y, z in metres), as a solve fitted it.
struct GroundPlaneFit {
  double a = 0, b = 0, c_m = 0;
  double residual_rms_m = 0;  // RMS distance of the inlier points to the plane, metres
  uint32_t points_used = 0;   // the inliers
};

struct RigCalibration {
  // Increases with every published calibration; 0 is the nominal one of the rig config.
  uint32_t version = 0;
  TimeNs stamp_ns = 0;  // the last trigger instant whose features went into it
  // The first trigger instant it applies to: a frame stamped earlier keeps the calibration it had.
  TimeNs apply_from_ns = 0;
  // In the rig config's order; each camera's calibration_version is `version` (FromMsg sets it,
  // ToMsg writes `version` alone).
  std::vector<CameraCalibration> cameras;
  GroundPlaneFit ground_plane_rig;
  double reprojection_rms_px = 0;  // over every camera's observations

  // The camera of this id, or nullptr when the calibration has none.
  const CameraCalibration* Find(const std::string& camera_id) const {
    for (const CameraCalibration& c : cameras) {
      if (c.camera_id == camera_id) return &c;
    }
    return nullptr;
  }
};

}  // namespace asparagus
