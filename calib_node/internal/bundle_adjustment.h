// Internal to asparagus_calib: the bundle adjustment (Ceres) over one rig pose per instant, one
// T_cam_rig per camera and the tracks' points, and the reprojection figures of its result.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "calib_node/internal/structure.h"
#include "calib_node/internal/tracks.h"
#include "calib_node/solver.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

// 6-vector (angle-axis, translation) of T_a_b, and back.
std::array<double, 6> ToParams(const Pose3& T);
Pose3 FromParams(const std::array<double, 6>& p);

// What the adjustment holds: the cameras (if any held: recovery of a knocked camera; else camera
// 0, and the metric scale from the baseline between scale_a and scale_b).
struct Gauge {
  std::vector<bool> held;  // empty or all false: a full solve
  int scale_a = 0, scale_b = 1;
  double baseline_m = 0;
  bool full() const;
};

// The adjusted poses (unposed instants stay unposed).
struct Adjusted {
  std::vector<Pose3> T_cam_rig;                   // per camera
  std::vector<std::optional<Pose3>> T_rig_world;  // per instant
};

// Stage 5: three rounds, Cauchy then Huber, each dropping the observations beyond the outlier
// threshold (four times it after the first) and the tracks left with fewer than two. The world
// (the first posed instant that has points) is held. Fails naming the problem: no points, a scale
// camera without points, Ceres' failure.
Result<Adjusted> BundleAdjust(const Poses& start, const std::vector<double>& focal_px, const Gauge& gauge,
                              const std::vector<std::string>& camera_ids, const config::CalibSolveOptions& options,
                              std::vector<Track>* tracks);

// The reprojection errors of the kept observations, per camera.
struct Reprojection {
  std::vector<double> sum_sq_px2;  // per camera
  std::vector<int> count;          // per camera
  double RmsPx(int camera) const;
  double TotalRmsPx() const;
};

// Stage 6: the kept observations' reprojection errors under the adjusted poses.
Reprojection MeasureReprojection(const Adjusted& adjusted, const std::vector<double>& focal_px,
                                 const std::vector<Track>& tracks);

}  // namespace asparagus::calib::internal
