// Internal to asparagus_calib: matching keypoints between two images (Hamming distances of ORB
// descriptors, Lowe's ratio, mutual best, essential-matrix RANSAC), guided by where the ground
// puts them under prior poses; and the drift watch's epipolar errors.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/solver.h"
#include "common/features.h"
#include "common/geometry.h"

namespace asparagus::calib::internal {

using IndexPairs = std::vector<std::pair<int, int>>;

// The options of the coarse pass: matching within the wide window finds a few dozen matches per
// pair on soil, so pairs with fewer than min_pair_matches (down to coarse_min_pair_matches)
// still count there.
config::CalibSolveOptions CoarseOptions(const config::CalibSolveOptions& options);

// a's rows against b's: CV_32S, one row per keypoint of a.
cv::Mat HammingDistances(const CameraFeatures& a, const CameraFeatures& b);

// Where, in the ground plane of the rig frame (z = 0), the ray of normalised point n of a camera
// at T_rig_cam meets it; nullopt for rays at or above the horizon.
std::optional<Eigen::Vector3d> GroundPoint(const Eigen::Vector2d& n, const Pose3& T_rig_cam);

// The normalised coordinates in image b of the ground points seen at na in image a, the ground
// having moved by shift_rig (rig frame) between the two images' instants; nullopt where the ray
// misses the ground or the point is behind b.
std::vector<std::optional<Eigen::Vector2d>> PredictOnGround(const std::vector<Eigen::Vector2d>& na,
                                                            const Pose3& T_rig_a, const Pose3& T_rig_b,
                                                            const Eigen::Vector2d& shift_rig);

// The ground's displacement (rig frame) between two images of one camera at different instants:
// the mode, on a 1 cm grid, of the displacements of every keypoint's best descriptor match, both
// put on the ground by the prior pose. Weak soil texture makes most best matches wrong, but they
// scatter while the right ones agree. nullopt without a clear mode.
std::optional<Eigen::Vector2d> GroundShift(const std::vector<Eigen::Vector2d>& na,
                                           const std::vector<Eigen::Vector2d>& nb, const cv::Mat& dist,
                                           const Pose3& T_rig_a, const Pose3& T_rig_b);

// Mutual best matches with Lowe's ratio, then essential-matrix RANSAC. With `predicted` (one
// entry per keypoint of a: its expected normalised position in b), only keypoints of b within
// window_px of the prediction compete: the ratio test then separates a match from its few
// neighbours instead of from the whole image of look-alike soil. Empty when fewer than
// min_pair_matches survive.
IndexPairs MatchNormalised(const cv::Mat& dist, const std::vector<Eigen::Vector2d>& na,
                           const std::vector<Eigen::Vector2d>& nb, double focal_px,
                           const std::vector<std::optional<Eigen::Vector2d>>* predicted, double window_px,
                           const config::CalibSolveOptions& options);

// One image of a solve: its features and their normalised coordinates, under its camera's prior.
struct ImageView {
  const CameraFeatures* features = nullptr;
  const std::vector<Eigen::Vector2d>* n = nullptr;
  Pose3 T_rig_cam = Pose3::Identity();
};

// Matches between two images under prior poses (the rig frame's ground at z = 0): guided by the
// ground when the images are of one instant, or of one camera at two instants (after estimating
// the ground's displacement, returned in *ground_shift); unguided otherwise.
IndexPairs MatchImages(const ImageView& a, const ImageView& b, bool same_instant, double focal_px,
                       double window_px, const config::CalibSolveOptions& options,
                       std::optional<Eigen::Vector2d>* ground_shift = nullptr);

// For the drift watch: the median epipolar (Sampson) error, pixels, of the verified matches
// between every pair of cameras of one instant under the given poses.
std::vector<PairError> EpipolarErrors(const RigCameras& cameras, const std::vector<Pose3>& T_rig_cam,
                                      const InstantFeatures& instant, const config::CalibSolveOptions& options);

}  // namespace asparagus::calib::internal
