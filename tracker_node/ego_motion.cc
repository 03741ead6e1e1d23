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

// Spear pixels a window may hold before its corner is dropped: LK then still locks onto the soil
// around, and the median rejects what the spear's edge drags along.
constexpr double kMaxSpearFraction = 0.15;

// True when the window of half-size `half` around `p` lies inside the image and at most
// kMaxSpearFraction of it is above `threshold` (spear evidence moves with the spear's projection,
// not with the ground).
bool GroundWindow(const cv::Mat& image, const cv::Point2f& p, int half, int threshold) {
  const int x = static_cast<int>(std::lround(p.x)) - half;
  const int y = static_cast<int>(std::lround(p.y)) - half;
  const int side = 2 * half + 1;
  if (x < 0 || y < 0 || x + side > image.cols || y + side > image.rows) return false;
  if (threshold >= 255) return true;
  const int allowed = static_cast<int>(kMaxSpearFraction * side * side);
  int spear = 0;
  for (int r = y; r < y + side; ++r) {
    const uint8_t* row = image.ptr<uint8_t>(r);
    for (int c = x; c < x + side; ++c) spear += row[c] > threshold;
  }
  return spear <= allowed;
}

double Median(std::vector<double>& values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  return values[mid];
}

}  // namespace

FlowResult FlowEgoMotion::Track(const std::vector<cv::Mat>& pyramid, const cv::Mat& image, double res,
                                const Eigen::Vector2d& predicted_translation_m) const {
  FlowResult result;
  const cv::Size window(options_.window_px, options_.window_px);
  const int half = options_.window_px / 2;
  // Ground points move against the rig: a rig translation d shifts the image by -d.
  const cv::Point2f predicted_px(static_cast<float>(-predicted_translation_m.x() / res),
                                 static_cast<float>(-predicted_translation_m.y() / res));
  std::vector<cv::Point2f> next(previous_corners_.size());
  for (size_t i = 0; i < next.size(); ++i) next[i] = previous_corners_[i] + predicted_px;
  std::vector<uint8_t> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, previous_corners_, next, status, error, window,
                           options_.pyramid_levels,
                           cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 10, 0.02),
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
    return result;
  }
  // Median first (robust to half the corners on spears, shadows or weeds moving differently),
  // then the mean and scatter of those near it.
  std::vector<double> sx = fx, sy = fy;
  const double mx = Median(sx), my = Median(sy);
  const double t2 = options_.inlier_threshold_px * options_.inlier_threshold_px;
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
    return result;
  }
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& f : inliers) sum += f;
  const Eigen::Vector2d mean = sum / result.inliers;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& f : inliers) scatter += (f - mean) * (f - mean).transpose();
  // Standard error of the mean, in metres; the floor covers what averaging cannot remove
  // (interpolation bias, a slightly tilted ground).
  const Eigen::Matrix2d cov_px = scatter / (static_cast<double>(result.inliers) * (result.inliers - 1));
  result.ok = true;
  result.motion.translation_m = -mean * res;
  result.motion.covariance_m2 =
      cov_px * res * res + Eigen::Matrix2d::Identity() * options_.min_sigma_m * options_.min_sigma_m;
  return result;
}

std::optional<Eigen::Vector2d> FlowEgoMotion::PhaseCorrelate(const std::vector<cv::Mat>& pyramid, double res) const {
  // Level images sit at even indices (derivatives between them).
  const int levels = static_cast<int>(std::min(previous_pyramid_.size(), pyramid.size()) / 2);
  if (levels == 0) return std::nullopt;
  const int level = std::min(2, levels - 1);
  cv::Mat a, b;
  previous_pyramid_[2 * level].convertTo(a, CV_32F);
  pyramid[2 * level].convertTo(b, CV_32F);
  if (a.size() != b.size()) return std::nullopt;
  cv::Mat window;
  cv::createHanningWindow(window, a.size(), CV_32F);
  double response = 0;
  const cv::Point2d shift = cv::phaseCorrelate(a, b, window, &response);
  if (!(response > 0.05)) return std::nullopt;
  const double scale = std::ldexp(res, level);
  return Eigen::Vector2d(-shift.x * scale, -shift.y * scale);
}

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
  // A copy, not a view of the caller's buffer: the pyramid serves again in the next call. The two
  // pyramids' buffers are reused from frame to frame (fresh megabytes each frame cost more in
  // page faults than the filtering).
  std::vector<cv::Mat>& pyramid = spare_pyramid_;
  cv::buildOpticalFlowPyramid(image, pyramid, window, options_.pyramid_levels, true, cv::BORDER_REFLECT_101,
                              cv::BORDER_CONSTANT, false);

  FlowResult result;
  if (!have_previous_ || !SameGrid(previous_grid_, current.grid)) {
    result.failure = "no previous ground image on the same grid";
  } else if (previous_corners_.empty()) {
    result.failure = "no corners in the previous ground image (no texture)";
  } else {
    result = Track(pyramid, image, current.grid.resolution_m_per_px, predicted_translation_m);
    if (!result.ok) {
      // LK seeded too far off (a jolt, a first frame at speed): a global phase correlation on a
      // coarse level gives a seed within a pixel or two, then LK again.
      const std::optional<Eigen::Vector2d> coarse = PhaseCorrelate(pyramid, current.grid.resolution_m_per_px);
      if (coarse) {
        FlowResult retry = Track(pyramid, image, current.grid.resolution_m_per_px, *coarse);
        if (retry.ok) {
          retry.used_phase_correlation = true;
          result = retry;
        } else {
          result.failure += "; after phase correlation: " + retry.failure;
        }
      }
    }
  }

  DetectCorners(pyramid, image);
  std::swap(previous_pyramid_, spare_pyramid_);
  previous_grid_ = current.grid;
  have_previous_ = true;
  return result;
}

void FlowEgoMotion::DetectCorners(const std::vector<cv::Mat>& pyramid, const cv::Mat& image) {
  // Shi-Tomasi response on the quarter-resolution level (a sixteenth of the work of the full
  // image; LK then tracks the points at full resolution, where any textured point serves), the
  // best one per cell of the minimum corner distance, away from spear pixels.
  const int level = std::min(2, static_cast<int>(pyramid.size() / 2) - 1);
  const cv::Mat& small = pyramid[2 * level];
  const int scale = 1 << level;
  cv::cornerMinEigenVal(small, eigen_, 3, 3);
  // Pixels whose LK window would reach a spear: the strongest responses lie right beside the
  // spears' edges, and taking them would leave their cells empty.
  const bool spears = options_.spear_threshold < 255;
  if (spears) {
    cv::threshold(small, near_spear_, options_.spear_threshold, 255, cv::THRESH_BINARY);
    const int reach = options_.window_px / (2 * scale) + 1;
    cv::dilate(near_spear_, near_spear_, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * reach + 1, 2 * reach + 1)));
  }
  const int cell = std::max(2, static_cast<int>(options_.min_corner_distance_px / scale));
  const int cells_x = (small.cols + cell - 1) / cell, cells_y = (small.rows + cell - 1) / cell;
  cell_best_.assign(static_cast<size_t>(cells_x) * cells_y, Candidate{0.f, 0, 0});
  float strongest = 0;
  for (int y = 0; y < small.rows; ++y) {
    const float* e = eigen_.ptr<float>(y);
    const uint8_t* v = spears ? near_spear_.ptr<uint8_t>(y) : nullptr;
    Candidate* row_cells = &cell_best_[static_cast<size_t>(y / cell) * cells_x];
    for (int x = 0; x < small.cols; ++x) {
      if (v && v[x]) continue;
      Candidate& c = row_cells[x / cell];
      if (e[x] > c.response) c = Candidate{e[x], x, y};
      strongest = std::max(strongest, e[x]);
    }
  }
  const float floor = static_cast<float>(options_.corner_quality) * strongest;
  candidates_.clear();
  for (const Candidate& c : cell_best_) {
    if (c.response > floor && c.response > 0) candidates_.push_back(c);
  }
  if (static_cast<int>(candidates_.size()) > options_.max_corners) {
    std::nth_element(candidates_.begin(), candidates_.begin() + options_.max_corners, candidates_.end(),
                     [](const Candidate& a, const Candidate& b) { return a.response > b.response; });
    candidates_.resize(options_.max_corners);
  }
  const int half = options_.window_px / 2;
  previous_corners_.clear();
  for (const Candidate& c : candidates_) {
    const cv::Point2f p(static_cast<float>(c.x * scale), static_cast<float>(c.y * scale));
    if (GroundWindow(image, p, half, options_.spear_threshold)) previous_corners_.push_back(p);
  }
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
