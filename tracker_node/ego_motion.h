// Ego-motion of the rig between successive trigger instants (paper section 3.3: u_k, v_k and their
// covariance from Lucas-Kanade optical flow on the ground-plane image), and its fusion with wheel
// odometry. Pure: images, twists and time come in as arguments.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common/geometry.h"

namespace asparagus::tracker {

struct EgoMotionOptions {
  int max_corners = 100;
  double corner_quality = 0.01;
  double min_corner_distance_px = 12;
  int window_px = 17;          // odd
  int pyramid_levels = 3;
  int spear_threshold = 200;   // fused-image value from which a pixel is spear evidence
  double inlier_threshold_px = 1.0;
  int min_inliers = 12;
  double min_sigma_m = 5e-5;   // floor of the per-frame flow sigma
  // Empty when usable, otherwise every problem, one per line.
  std::string Problems() const;
};

// A fused ground image (CV_8UC1) and the ground rectangle it samples (rig frame).
struct GroundImage {
  cv::Mat image;
  GroundGrid grid;
};

// Translation of the rig between two instants, expressed in the earlier rig frame, metres, with
// its 2x2 covariance, m^2.
struct PlanarMotion {
  Eigen::Vector2d translation_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
};

struct FlowResult {
  bool ok = false;
  PlanarMotion motion;
  int corners = 0;   // detected in the earlier image, off spear pixels
  int tracked = 0;   // followed by LK into the later image
  int inliers = 0;   // agreeing with the median flow
  bool used_phase_correlation = false;  // LK needed a coarse global seed
  std::string failure;  // why not ok
};

// LK flow between the previous and the current fused ground image. Keeps the previous image's
// pyramid and corners, so each frame's cost is one corner detection, one pyramid and one LK.
class FlowEgoMotion {
 public:
  // Throws std::invalid_argument listing the problems of `options`.
  explicit FlowEgoMotion(const EgoMotionOptions& options);

  // Motion of the rig from the image given in the previous call to this one. `predicted` (same
  // convention) seeds LK so that 20-80 mm per frame stays within the pyramid's reach. Not ok on
  // the first call, after a change of grid, or when fewer than min_inliers corners agree (low
  // texture, a ground covered with spears). Throws std::invalid_argument for an image that is not
  // CV_8UC1 or does not match its grid.
  FlowResult Update(const GroundImage& current, const Eigen::Vector2d& predicted_translation_m);
  // Forgets the previous image (the next Update is a first call).
  void Reset();

 private:
  FlowResult Track(const std::vector<cv::Mat>& pyramid, const cv::Mat& image, double res,
                   const Eigen::Vector2d& predicted_translation_m) const;
  std::optional<Eigen::Vector2d> PhaseCorrelate(const std::vector<cv::Mat>& pyramid, double res) const;

  void DetectCorners(const std::vector<cv::Mat>& pyramid, const cv::Mat& image);

  struct Candidate {
    float response;
    int x, y;
  };
  EgoMotionOptions options_;
  std::vector<cv::Mat> previous_pyramid_, spare_pyramid_;
  cv::Mat eigen_, near_spear_;
  std::vector<Candidate> cell_best_, candidates_;
  std::vector<cv::Point2f> previous_corners_;
  GroundGrid previous_grid_;
  bool have_previous_ = false;
};

// Rig velocity from odometry (rig frame), m/s, and its covariance, (m/s)^2; yaw rate about z,
// rad/s, and its variance.
struct Odometry {
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();
  Eigen::Matrix2d velocity_covariance = Eigen::Matrix2d::Identity() * 1e-4;
  double yaw_rate_rad_s = 0;
  double yaw_rate_variance = 0;
};

// Inverse-covariance fusion of two estimates of the same motion.
PlanarMotion FuseMotions(const PlanarMotion& a, const PlanarMotion& b);

}  // namespace asparagus::tracker
