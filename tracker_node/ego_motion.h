// Ego-motion of the rig between successive trigger instants (paper section 3.3: u_k, v_k and their
// covariance from Lucas-Kanade optical flow on the ground-plane image), and its fusion with wheel
// odometry. Pure: images, twists and time come in as arguments.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/geometry.h"
#include "common/ground_image.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::tracker {

// The fused ground image is a probability map: its soil holds only faint structure (the map's
// response to soil colour, levels ~20-70 per camera) under per-frame sensor noise, and only the
// structure coarser than ~4 mm moves rigidly with the ground. So the flow works on a working
// level `working_scale` times coarser than the image, band-passed (difference of Gaussians), with
// spear evidence, uncovered ground and any other outlier (tile edges, heads, weeds) masked out,
// and LK follows square patches of it (not corners: the strongest corners of this image are tile
// edges and spear arms, which do not move with the ground). Its options are
// config::EgoMotionConfig's (tracker_node_config.proto: each with its unit, rule and default).

// Empty when `options` is usable, otherwise every problem, one per line: the schema's rules
// (CheckConfigRules; unset fields take their defaults) and the one it cannot state, an odd window.
std::string EgoMotionProblems(const config::EgoMotionConfig& options);

// Translation of the rig between two instants, expressed in the earlier rig frame, metres, with
// its 2x2 covariance, m^2.
struct PlanarMotion {
  Eigen::Vector2d translation_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
};

struct FlowResult {
  bool ok = false;
  PlanarMotion motion;
  int patches = 0;   // chosen in the earlier image: textured, on unmasked ground
  int tracked = 0;   // followed by LK onto unmasked ground of the later image
  int inliers = 0;   // agreeing with the median motion
  bool used_phase_correlation = false;  // LK needed a global seed
  std::string failure;  // why not ok
};

// LK flow between the previous and the current fused ground image. Keeps the previous image's
// working level, pyramid and patches, so each frame's cost is one preparation and one LK.
class FlowEgoMotion {
 public:
  // Throws std::invalid_argument listing the problems of `options` (EgoMotionProblems).
  explicit FlowEgoMotion(const config::EgoMotionConfig& options);

  // Motion of the rig from the image given in the previous call to this one. `predicted` (same
  // convention) seeds LK; when LK fails from it (a jolt, no speed known yet) a phase correlation
  // of the two working levels seeds it again. Not ok on the first call, after a change of grid,
  // or when fewer than min_inliers patches agree (low texture, a ground covered with spears):
  // the caller then falls back to odometry or prediction. Throws std::invalid_argument for an
  // image that is not CV_8UC1 or does not match its grid.
  FlowResult Update(const GroundImage& current, const Eigen::Vector2d& predicted_translation_m);
  // Forgets the previous image (the next Update is a first call).
  void Reset();

  // The previous image, the whole of this object's state across calls (its working level and
  // patches follow from it); empty before the first Update.
  const GroundImage& previous() const { return previous_image_; }
  // Continues from `previous` as if it had been the last Update's image (a checkpoint). Throws
  // std::invalid_argument for an image that Update would refuse.
  void RestorePrevious(const GroundImage& previous);

 private:
  // The working level of one image.
  struct Level {
    cv::Mat band;     // CV_32F, band-passed, 0 where masked
    cv::Mat band8;    // CV_8U, band * gain + 128: what LK follows
    cv::Mat valid;    // CV_8U, 1 where usable ground
    cv::Mat valid_sum;  // CV_32S integral of valid
    std::vector<cv::Mat> pyramid;
  };
  void Prepare(const cv::Mat& image, Level& level);
  void Shrink(const cv::Mat& whole, cv::Mat& out);
  void ChoosePatches(const Level& level);
  FlowResult Track(const Level& current, double res, const cv::Point2f& seed_px) const;
  std::optional<cv::Point2f> PhaseCorrelate(const Level& current) const;

  config::EgoMotionConfig options_;
  Level previous_, current_;
  cv::Mat small_, spear_, small_spear_, value_, weight_, blur_, outer_, thin_;
  cv::Mat gx_, gy_, product_, sxx_, syy_, sxy_, inner_kernel_, outer_kernel_;
  cv::Mat half_[2];
  struct Candidate {
    double response;
    cv::Point2f p;
  };
  std::vector<Candidate> candidates_;
  std::vector<cv::Point2f> patches_;
  GroundGrid previous_grid_;
  bool have_previous_ = false;
  GroundImage previous_image_;  // a copy: the caller's buffer may be reused
};

// Inverse-covariance fusion of two estimates of the same motion.
PlanarMotion FuseMotions(const PlanarMotion& a, const PlanarMotion& b);

// Whether wheel odometry still agrees with the ground's flow: over the last `window_steps` steps
// that had both, the summed difference against the summed covariances (squared Mahalanobis
// distance, 2 degrees of freedom) beyond `chi2`. A slipping wheel over-reads by a few millimetres a
// step, under one flow's sigma, but that accumulates over the steps while the flow's errors do not.
class OdometryGate {
 public:
  // Throws std::invalid_argument for chi2 <= 0 or window_steps < 1.
  OdometryGate(double chi2, int window_steps);
  // Takes this step's pair; true when its odometry is to be left out.
  bool Reject(const PlanarMotion& flow, const PlanarMotion& odometry);

  using Pair = std::pair<Eigen::Vector2d, Eigen::Matrix2d>;  // difference, summed covariance
  // The window, oldest first (a checkpoint's); Restore throws std::invalid_argument for more pairs
  // than the window holds.
  const std::deque<Pair>& pairs() const { return pairs_; }
  void Restore(std::deque<Pair> pairs);

 private:
  double chi2_;
  size_t window_steps_;
  std::deque<Pair> pairs_;
};

}  // namespace asparagus::tracker
