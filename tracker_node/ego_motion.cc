#include "tracker_node/ego_motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace asparagus::tracker {

std::string EgoMotionOptions::Problems() const {
  std::ostringstream out;
  if (max_corners < 8) out << "max_corners must be >= 8, is " << max_corners << "\n";
  if (!(corner_quality > 0 && corner_quality <= 1)) out << "corner_quality must be in (0, 1], is " << corner_quality << "\n";
  if (!(min_corner_distance_px >= 1)) out << "min_corner_distance_px must be >= 1, is " << min_corner_distance_px << "\n";
  if (window_px < 5 || window_px % 2 == 0) out << "window_px must be odd and >= 5, is " << window_px << "\n";
  if (pyramid_levels < 0 || pyramid_levels > 6) out << "pyramid_levels must be in [0, 6], is " << pyramid_levels << "\n";
  if (spear_threshold < 0 || spear_threshold > 255) out << "spear_threshold must be in [0, 255], is " << spear_threshold << "\n";
  if (!(inlier_threshold_px > 0)) out << "inlier_threshold_px must be > 0, is " << inlier_threshold_px << "\n";
  if (min_inliers < 3) out << "min_inliers must be >= 3, is " << min_inliers << "\n";
  if (!(min_sigma_m > 0)) out << "min_sigma_m must be > 0, is " << min_sigma_m << "\n";
  return out.str();
}

FlowEgoMotion::FlowEgoMotion(const EgoMotionOptions& options) : options_(options) {
  const std::string problems = options.Problems();
  if (!problems.empty()) throw std::invalid_argument("FlowEgoMotion options:\n" + problems);
}

void FlowEgoMotion::Reset() {
  have_previous_ = false;
  previous_pyramid_.clear();
  previous_corners_.clear();
}

namespace {

bool SameGrid(const GroundGrid& a, const GroundGrid& b) {
  return a.width_px == b.width_px && a.height_px == b.height_px && a.origin_x_m == b.origin_x_m &&
         a.origin_y_m == b.origin_y_m && a.resolution_m_per_px == b.resolution_m_per_px;
}

// True when the window of half-size `half` around `p` lies inside the image and holds no pixel
// above `threshold` (spear evidence moves with the spear's projection, not with the ground).
bool GroundWindow(const cv::Mat& image, const cv::Point2f& p, int half, int threshold) {
  const int x = static_cast<int>(std::lround(p.x)) - half;
  const int y = static_cast<int>(std::lround(p.y)) - half;
  const int side = 2 * half + 1;
  if (x < 0 || y < 0 || x + side > image.cols || y + side > image.rows) return false;
  if (threshold >= 255) return true;
  for (int r = y; r < y + side; ++r) {
    const uint8_t* row = image.ptr<uint8_t>(r);
    for (int c = x; c < x + side; ++c) {
      if (row[c] > threshold) return false;
    }
  }
  return true;
}

double Median(std::vector<double>& values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  return values[mid];
}

}  // namespace

FlowResult FlowEgoMotion::Update(const GroundImage& current, const Eigen::Vector2d& predicted_translation_m) {
  const cv::Mat& image = current.image;
  if (image.type() != CV_8UC1) {
    throw std::invalid_argument("FlowEgoMotion: the ground image must be CV_8UC1 (8-bit, one channel)");
  }
  if (image.cols != current.grid.width_px || image.rows != current.grid.height_px) {
    std::ostringstream out;
    out << "FlowEgoMotion: the ground image is " << image.cols << "x" << image.rows
        << " px but its grid is " << current.grid.width_px << "x" << current.grid.height_px;
    throw std::invalid_argument(out.str());
  }
  if (!(current.grid.resolution_m_per_px > 0)) {
    throw std::invalid_argument("FlowEgoMotion: the grid's resolution must be > 0");
  }

  const cv::Size window(options_.window_px, options_.window_px);
  const int half = options_.window_px / 2;
  std::vector<cv::Mat> pyramid;
  // A copy, not a view of the caller's buffer: the pyramid serves again in the next call.
  cv::buildOpticalFlowPyramid(image, pyramid, window, options_.pyramid_levels, true, cv::BORDER_REFLECT_101,
                              cv::BORDER_CONSTANT, false);

  FlowResult result;
  if (!have_previous_ || !SameGrid(previous_grid_, current.grid)) {
    result.failure = "no previous ground image on the same grid";
  } else if (previous_corners_.empty()) {
    result.failure = "no corners in the previous ground image (no texture)";
  } else {
    const double res = current.grid.resolution_m_per_px;
    // Ground points move against the rig: a rig translation d shifts the image by -d.
    const cv::Point2f predicted_px(static_cast<float>(-predicted_translation_m.x() / res),
                                   static_cast<float>(-predicted_translation_m.y() / res));
    std::vector<cv::Point2f> next(previous_corners_.size());
    for (size_t i = 0; i < next.size(); ++i) next[i] = previous_corners_[i] + predicted_px;
    std::vector<uint8_t> status;
    std::vector<float> error;
    cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, previous_corners_, next, status, error, window,
                             options_.pyramid_levels,
                             cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 0.01),
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<double> fx, fy;
    fx.reserve(next.size());
    fy.reserve(next.size());
    for (size_t i = 0; i < next.size(); ++i) {
      if (!status[i] || !GroundWindow(image, next[i], half, options_.spear_threshold)) continue;
      fx.push_back(next[i].x - previous_corners_[i].x);
      fy.push_back(next[i].y - previous_corners_[i].y);
    }
    result.corners = static_cast<int>(previous_corners_.size());
    result.tracked = static_cast<int>(fx.size());
    if (result.tracked < options_.min_inliers) {
      result.failure = "only " + std::to_string(result.tracked) + " corners tracked";
    } else {
      // Median first (robust to half the corners on spears, shadows or weeds moving differently),
      // then the mean and scatter of those near it.
      std::vector<double> sx = fx, sy = fy;
      const double mx = Median(sx), my = Median(sy);
      const double t2 = options_.inlier_threshold_px * options_.inlier_threshold_px;
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
      std::vector<Eigen::Vector2d> inliers;
      inliers.reserve(fx.size());
      for (size_t i = 0; i < fx.size(); ++i) {
        const double dx = fx[i] - mx, dy = fy[i] - my;
        if (dx * dx + dy * dy <= t2) inliers.emplace_back(fx[i], fy[i]);
      }
      result.inliers = static_cast<int>(inliers.size());
      if (result.inliers < options_.min_inliers) {
        result.failure = "only " + std::to_string(result.inliers) + " of " + std::to_string(result.tracked) +
                         " tracked corners agree on one motion";
      } else {
        for (const auto& f : inliers) sum += f;
        const Eigen::Vector2d mean = sum / result.inliers;
        for (const auto& f : inliers) scatter += (f - mean) * (f - mean).transpose();
        // Standard error of the mean, in metres; the floor covers what averaging cannot remove
        // (interpolation bias, a slightly tilted ground).
        const Eigen::Matrix2d cov_px = scatter / (static_cast<double>(result.inliers) * (result.inliers - 1));
        result.ok = true;
        result.motion.translation_m = -mean * res;
        result.motion.covariance_m2 = cov_px * res * res +
                                      Eigen::Matrix2d::Identity() * options_.min_sigma_m * options_.min_sigma_m;
      }
    }
  }

  // Corners for the next frame, away from spear evidence and from the border.
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(image, corners, options_.max_corners, options_.corner_quality,
                          options_.min_corner_distance_px);
  previous_corners_.clear();
  for (const cv::Point2f& c : corners) {
    if (GroundWindow(image, c, half, options_.spear_threshold)) previous_corners_.push_back(c);
  }
  previous_pyramid_ = std::move(pyramid);
  previous_grid_ = current.grid;
  have_previous_ = true;
  return result;
}

PlanarMotion FuseMotions(const PlanarMotion& a, const PlanarMotion& b) {
  const Eigen::Matrix2d ia = a.covariance_m2.inverse();
  const Eigen::Matrix2d ib = b.covariance_m2.inverse();
  PlanarMotion out;
  out.covariance_m2 = (ia + ib).inverse();
  out.translation_m = out.covariance_m2 * (ia * a.translation_m + ib * b.translation_m);
  return out;
}

}  // namespace asparagus::tracker
