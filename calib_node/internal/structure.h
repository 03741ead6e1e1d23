// Internal to asparagus_calib: the solve's starting structure. Points by linear triangulation and
// rig poses per instant by PnP on them (or from the ground's shift), before the bundle adjustment.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "calib_node/calibration.h"
#include "calib_node/internal/tracks.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

// Linear multi-view triangulation of observations seen from T_cam_world (one pose and focal
// length per observation); nullopt with fewer than 2 observations, behind a camera, inconsistent
// beyond max_px, or with less than a degree between the most distant rays.
std::optional<Eigen::Vector3d> Triangulate(const std::vector<Observation>& obs,
                                           const std::vector<Pose3>& T_cam_world,
                                           const std::vector<double>& focal, double max_px);

// The rig's cameras and its pose at each instant; the world is the rig at instant `first`.
struct Poses {
  std::vector<Pose3> T_cam_rig;                   // per camera
  std::vector<std::optional<Pose3>> T_rig_world;  // per instant; nullopt: not posed
  int first = -1;                                 // the first instant with features
  bool Posed(int instant) const { return T_rig_world[static_cast<size_t>(instant)].has_value(); }
};

// Triangulates every track from its kept observations at posed instants (within max_px): sets its
// p_world and valid.
void TriangulateTracks(const Poses& poses, const std::vector<double>& focal_px, double max_px,
                       std::vector<Track>* tracks);

// Stage 4: starting poses. Cameras at their prior poses; the first instant with features is the
// world (or, given `initial`, the poses of an earlier pass from it on); every later instant posed
// by PnP on the points triangulated so far, else moved by the cameras' median ground shift from
// the instant before. Leaves the tracks triangulated under the poses. Fails without features.
Result<Poses> InitialPoses(const Images& images, const std::vector<Pose3>& prior_T_rig_cam,
                           const std::vector<double>& focal_px, MatchGraph* graph,
                           const std::vector<std::optional<Pose3>>* initial, std::vector<Track>* tracks);

}  // namespace asparagus::calib::internal
