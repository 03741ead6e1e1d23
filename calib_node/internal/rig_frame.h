// Internal to asparagus_calib: the last stages of a solve. The ground as the rig saw it at each
// instant, and the output rig frame derived from the mean ground and the travel.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "calib_node/internal/bundle_adjustment.h"
#include "calib_node/internal/tracks.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

// The mean of the instants' ground planes, in the adjusted (solve) rig frame.
struct InstantGrounds {
  std::vector<int> instants;  // those with a ground plane, ascending
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; n . p + d = 0
  double d = 0;
  GroundPlane plane;  // the same plane as z = a x + b y + c
  int ground_points = 0;          // points that are an inlier at some instant
  double plane_residual_mm = 0;   // RMS distance of the inliers to their instant's plane
};

// Stage 7: at each posed instant, RANSAC and least squares over the valid tracks' points observed
// then, in that instant's rig frame; their mean. One plane through all the points in the world
// would suffer from the reconstruction's drift along the travel (temporal matches are its weakest
// links: over 16 instants on the farm preset only 59 % of the points fitted one 3 mm band), and
// a rotation error of one instant's pose would tilt the mean. An instant with fewer than
// min_instant_ground_points points seen then, or on its plane, is left out. Fails without any
// instant's plane.
Result<InstantGrounds> FitInstantGrounds(const Adjusted& adjusted, const std::vector<Track>& tracks,
                                         const config::CalibSolveOptions& options);

// The output rig frame relative to the solve's, and the rig's travel.
struct OutputFrame {
  Pose3 T_out_s = Pose3::Identity();
  double travel_m = 0;  // between the first and last instants with a ground
};

// Stage 8. A full solve's frame: z orthogonal to the mean ground, x along the travel between the
// first and last instants with a ground as seen from the rig on average over those instants (seen
// from the first instant alone, its rotation error, 0.08 deg of yaw measured on the lab preset,
// became the frame's) when it is at least min_heading_travel_m, and the in-ground origin such
// that the cameras' centroid is at centroid_xy_m. Otherwise (some cameras held) the solve's frame.
OutputFrame DeriveOutputFrame(const Adjusted& adjusted, const InstantGrounds& grounds, bool full,
                              const Eigen::Vector2d& centroid_xy_m, const config::CalibSolveOptions& options);

// Stage 9: the solution in the output frame.
Solution Express(const Adjusted& adjusted, const InstantGrounds& grounds, const OutputFrame& frame,
                 const Reprojection& reprojection, const std::vector<std::string>& camera_ids, int points_used);

}  // namespace asparagus::calib::internal
