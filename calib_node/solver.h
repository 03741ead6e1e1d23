// Structure from motion over the rig's sparse features: matching across cameras and over time
// (ratio test, mutual best, essential-matrix RANSAC), rig poses by PnP, triangulation, and bundle
// adjustment (Ceres) over one rig pose per instant, one fixed T_rig_cam per camera and the points;
// then the ground plane and the rig frame.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "common/config/rig.pb.h"
#include "common/features.h"
#include "common/geometry.h"

namespace asparagus::calib {

// The cameras of a solve, in rig-config order.
struct RigCameras {
  std::vector<std::string> ids;
  std::vector<CameraModel> models;  // intrinsics from configuration
  int Index(const std::string& id) const;  // -1 when unknown
};
RigCameras CamerasOf(const config::Rig& rig);

struct SolveProblem {
  RigCameras cameras;
  // Starting poses (the current calibration's rig frame, or the nominal one).
  std::vector<Pose3> prior_T_rig_cam;
  // Cameras held at their prior pose. None held: a full solve, whose metric scale comes from
  // `baseline_m` between cameras scale_a and scale_b and whose rig frame is then re-derived
  // (z orthogonal to the mean of the ground planes fitted at each instant in that instant's rig
  // frame, x along the travel as seen from the rig on average over the instants when it moved at
  // least `min_heading_travel_m`, else the prior x projected on the ground; the in-ground origin
  // such that the cameras' centroid keeps `centroid_xy_m`, the nominal rig's). Some held: they fix the
  // scale and the rig frame, and only the others move (recovery of a knocked camera).
  std::vector<bool> held;
  int scale_a = 0;
  int scale_b = 1;
  double baseline_m = 0;
  Eigen::Vector2d centroid_xy_m = Eigen::Vector2d::Zero();
};

struct Solution {
  std::vector<CameraPose> cameras;  // rig-config order, T_rig_cam in the output rig frame
  GroundPlane ground_plane;         // in the output rig frame: the mean of the instants' planes
  Quality quality;
  // T_rig_world of every instant that could be posed and had a ground plane (world: fixed to the
  // ground), in the output rig frame; the others are absent from `posed_instants`.
  std::vector<int> posed_instants;
  std::vector<Pose3> T_rig_world;
  double travel_m = 0;  // rig travel between the first and last posed instants
};

// Runs the solve: a coarse pass of matching guided by the prior within match_window_px, then a
// fine pass within fine_match_window_px of where the coarse solution puts each keypoint, starting
// from its rig poses. Fails with a reason when the features do not support one (too few matches,
// instants that cannot be posed, too few points, no ground plane).
Result<Solution> Solve(const SolveProblem& problem, const std::vector<InstantFeatures>& instants,
                       const config::CalibSolveOptions& options);

// The drift watch's figure for one pair of cameras at one instant: the median epipolar (Sampson)
// error, pixels, of their verified matches under the current calibration.
struct PairError {
  int camera_a = 0;
  int camera_b = 0;
  int matches = 0;
  double median_px = 0;
};

}  // namespace asparagus::calib
