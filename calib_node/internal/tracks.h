// Internal to asparagus_calib: the first stages of a solve. The instants' images with normalised
// keypoints, their matches (across cameras at one instant, of each camera over successive
// instants), and the feature tracks those matches join.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/solver.h"
#include "common/features.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

// One camera's image at one instant; observation ids first_id .. first_id + n.size() - 1.
struct Image {
  const CameraFeatures* features = nullptr;  // nullptr: the camera sent nothing then
  std::vector<Eigen::Vector2d> n;            // normalised, undistorted keypoints
  int first_id = 0;
};

struct Images {
  std::vector<std::vector<Image>> at;  // [instant][camera in rig order]
  int num_ids = 0;                     // observation ids in all
  int instants() const { return static_cast<int>(at.size()); }
  int cameras() const { return at.empty() ? 0 : static_cast<int>(at[0].size()); }
  // The first instant with any camera's features, or -1.
  int FirstWithFeatures() const;
};

// Stage 1: every instant's features by camera, normalised (features of unknown cameras ignored).
Images NormaliseImages(const RigCameras& cameras, const std::vector<InstantFeatures>& instants);

// Union-find over observation ids.
class Disjoint {
 public:
  explicit Disjoint(int n);
  int Find(int x);
  void Join(int a, int b);

 private:
  std::vector<int> parent_;
};

struct MatchGraph {
  explicit MatchGraph(int num_ids) : sets(num_ids) {}
  Disjoint sets;  // observation ids joined by matches
  // [t]: the ground's displacement from instant t to t + 1 (rig frame), one per camera whose
  // temporal pair matched, for posing the instants that PnP cannot pose.
  std::vector<std::vector<Eigen::Vector2d>> shifts;
};

// Stage 2: the matches of every camera pair at each instant and of each camera from one instant to
// the next, guided by the cameras' prior poses within window_px.
MatchGraph MatchAll(const Images& images, const std::vector<Pose3>& prior_T_rig_cam,
                    const std::vector<double>& focal_px, double window_px,
                    const config::CalibSolveOptions& options);

struct Observation {
  int instant = 0;  // index into the solve's instants
  int camera = 0;
  Eigen::Vector2d n;  // undistorted normalised coordinates
  bool kept = true;   // false once the bundle adjustment finds it an outlier
};

struct Track {
  std::vector<Observation> obs;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  bool valid = false;  // triangulated (and, after the bundle adjustment, still seen twice)
};

// Stage 3: the connected observations of two or more images, dropping those that hold two
// keypoints of one image; in the order of their roots.
std::vector<Track> BuildTracks(const Images& images, Disjoint& sets);

}  // namespace asparagus::calib::internal
