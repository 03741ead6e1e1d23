#include "tracker_node/ego_motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "common/config.h"

namespace asparagus::tracker {

namespace {

// Band of the working level that moves with the ground, working-level pixels: finer than the
// inner sigma is mostly per-frame noise, coarser than the outer one holds the tiles' overlap
// steps (fixed to the rig) more than soil.
constexpr double kBandInnerSigma = 1.0;
constexpr double kBandOuterSigma = 4.0;
// Masked pixels grow by this much, working-level pixels (a spear's blurred rim, a head's halo).
constexpr int kMaskMargin = 2;
// A patch is used when at least this share of its window is unmasked, in both images.
constexpr double kMinValidFraction = 0.9;
// Band values map to 8 bits for LK as 128 + kLevelsPerSigma * value / RMS (clipping at 8.5 RMS,
// about where outliers are masked).
constexpr double kLevelsPerSigma = 15.0;

bool SameGrid(const GroundGrid& a, const GroundGrid& b) {
  return a.width_px == b.width_px && a.height_px == b.height_px && a.origin_x_m == b.origin_x_m &&
         a.origin_y_m == b.origin_y_m && a.resolution_m_per_px == b.resolution_m_per_px;
}

double Median(std::vector<double>& values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  return values[mid];
}

// Sum of the integral image `sum` over `r` (inside the image).
int RectSum(const cv::Mat& sum, const cv::Rect& r) {
  return sum.at<int>(r.y + r.height, r.x + r.width) - sum.at<int>(r.y, r.x + r.width) -
         sum.at<int>(r.y + r.height, r.x) + sum.at<int>(r.y, r.x);
}

// The LK window centred at `p` lies inside `level` and is mostly unmasked.
bool UsableWindow(const cv::Mat& valid_sum, const cv::Point2f& p, int window) {
  const int half = window / 2;
  const cv::Rect r(static_cast<int>(std::lround(p.x)) - half, static_cast<int>(std::lround(p.y)) - half, window, window);
  if (r.x < 0 || r.y < 0 || r.x + r.width >= valid_sum.cols || r.y + r.height >= valid_sum.rows) return false;
  return RectSum(valid_sum, r) >= kMinValidFraction * window * window;
}

}  // namespace

std::string EgoMotionProblems(const config::EgoMotionConfig& options) {
  std::string out = ConfigRuleProblems(options, "ego_motion");
  if (options.window_px() % 2 == 0) out += "ego_motion: window_px: must be odd, got " + std::to_string(options.window_px()) + "\n";
  return out;
}

FlowEgoMotion::FlowEgoMotion(const config::EgoMotionConfig& options) : options_(options) {
  const std::string problems = EgoMotionProblems(options);
  if (!problems.empty()) throw std::invalid_argument("FlowEgoMotion options:\n" + problems);
  // Kernels cut at 2 sigma: a band-pass, not a measurement, and a third of the work.
  inner_kernel_ = cv::getGaussianKernel(2 * static_cast<int>(std::ceil(2 * kBandInnerSigma)) + 1, kBandInnerSigma, CV_32F);
  outer_kernel_ = cv::getGaussianKernel(2 * static_cast<int>(std::ceil(2 * kBandOuterSigma)) + 1, kBandOuterSigma, CV_32F);
}

void FlowEgoMotion::Shrink(const cv::Mat& whole, cv::Mat& out) {
  // The mean of each working pixel's image pixels; halving twice takes OpenCV's fast path and is
  // the same mean (six times faster than one quartering).
  int s = static_cast<int>(options_.working_scale());
  const cv::Size size(whole.cols / s, whole.rows / s);
  const cv::Mat* in = &whole;
  cv::Mat* buffers[2] = {&half_[0], &half_[1]};
  int b = 0;
  while (s % 2 == 0 && s > 2) {
    cv::resize(*in, *buffers[b], cv::Size(in->cols / 2, in->rows / 2), 0, 0, cv::INTER_AREA);
    in = buffers[b];
    b ^= 1;
    s /= 2;
  }
  cv::resize(*in, out, size, 0, 0, cv::INTER_AREA);
}

void FlowEgoMotion::Reset() {
  have_previous_ = false;
  patches_.clear();
  previous_image_ = GroundImage();
}

void FlowEgoMotion::Prepare(const cv::Mat& image, Level& level) {
  const int s = static_cast<int>(options_.working_scale());
  const cv::Size size(image.cols / s, image.rows / s);
  // Whole working pixels only: working pixel u then covers image pixels [u s, (u + 1) s).
  const cv::Mat whole = image(cv::Rect(0, 0, size.width * s, size.height * s));
  Shrink(whole, small_);
  // Spear evidence anywhere in a working pixel (an arm's projection moves faster than the
  // ground). Uncovered ground is not told from black soil (both 0): patches there have no
  // texture and are not chosen.
  cv::Mat& invalid = level.valid;
  invalid.create(size, CV_8U);
  invalid.setTo(0);
  if (options_.spear_threshold() < 255) {
    cv::threshold(whole, spear_, options_.spear_threshold(), 255, cv::THRESH_BINARY);
    Shrink(spear_, small_spear_);
    cv::threshold(small_spear_, small_spear_, 0, 255, cv::THRESH_BINARY);
    cv::bitwise_or(invalid, small_spear_, invalid);
  }
  // Band-pass by normalised convolution over the rest: a spear's or the tiles' edge blurred into
  // the soil around would move with the spear, or stay with the rig.
  small_.convertTo(value_, CV_32F);
  cv::compare(invalid, 0, weight_, cv::CMP_EQ);
  weight_.convertTo(weight_, CV_32F, 1.0 / 255);
  cv::multiply(value_, weight_, value_);
  cv::sepFilter2D(value_, level.band, CV_32F, inner_kernel_, inner_kernel_);
  cv::sepFilter2D(weight_, blur_, CV_32F, inner_kernel_, inner_kernel_);
  cv::max(blur_, 1e-3, blur_);
  cv::divide(level.band, blur_, level.band);
  cv::sepFilter2D(value_, outer_, CV_32F, outer_kernel_, outer_kernel_);
  cv::sepFilter2D(weight_, blur_, CV_32F, outer_kernel_, outer_kernel_);
  // Where the weights are thin (beside a large masked area) the band is little but noise.
  cv::compare(blur_, 0.5, thin_, cv::CMP_LT);
  cv::bitwise_or(invalid, thin_, invalid);
  cv::max(blur_, 1e-3, blur_);
  cv::divide(outer_, blur_, outer_);
  level.band -= outer_;

  // RMS of the band over the unmasked ground, then its outliers: heads, weeds, whatever stands
  // out of the soil. The RMS, not a median: the soil of a good map is mostly black with sparse
  // specks, whose median is zero.
  double sum2 = 0;
  long count = 0;
  for (int y = 0; y < size.height; y += 2) {
    const float* b = level.band.ptr<float>(y);
    const uint8_t* m = invalid.ptr<uint8_t>(y);
    for (int x = y % 4 / 2; x < size.width; x += 2) {
      if (!m[x]) sum2 += static_cast<double>(b[x]) * b[x], ++count;
    }
  }
  const double sigma = count ? std::sqrt(sum2 / static_cast<double>(count)) : 0.0;
  if (sigma > 0) {
    const float limit = static_cast<float>(options_.outlier_sigmas() * sigma);
    for (int y = 0; y < size.height; ++y) {
      const float* b = level.band.ptr<float>(y);
      uint8_t* m = invalid.ptr<uint8_t>(y);
      for (int x = 0; x < size.width; ++x) m[x] = (m[x] || std::abs(b[x]) > limit) ? 255 : 0;
    }
  }
  cv::dilate(invalid, invalid,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kMaskMargin + 1, 2 * kMaskMargin + 1)));
  level.band.setTo(0, invalid);
  const double gain = sigma > 0 ? kLevelsPerSigma / sigma : 1.0;
  level.band.convertTo(level.band8, CV_8U, gain, 128);
  cv::compare(invalid, 0, level.valid, cv::CMP_EQ);  // 255 where usable
  cv::threshold(level.valid, level.valid, 0, 1, cv::THRESH_BINARY);
  cv::integral(level.valid, level.valid_sum, CV_32S);
  const int w = static_cast<int>(options_.window_px());
  cv::buildOpticalFlowPyramid(level.band8, level.pyramid, cv::Size(w, w), static_cast<int>(options_.pyramid_levels()), true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
}

void FlowEgoMotion::ChoosePatches(const Level& level) {
  // Shi-Tomasi response of each whole window (the structure tensor summed over it): LK's
  // precision in its weakest direction.
  const cv::Mat& b = level.band8;
  const int w = static_cast<int>(options_.window_px()), half = w / 2;
  const int step = static_cast<int>(std::lround(options_.min_corner_distance_px()));
  cv::Sobel(b, gx_, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(b, gy_, CV_32F, 0, 1, 3, 1.0 / 8);
  const cv::Size box(w, w);
  cv::multiply(gx_, gx_, product_);
  cv::boxFilter(product_, sxx_, CV_32F, box, cv::Point(-1, -1), false);
  cv::multiply(gy_, gy_, product_);
  cv::boxFilter(product_, syy_, CV_32F, box, cv::Point(-1, -1), false);
  cv::multiply(gx_, gy_, product_);
  cv::boxFilter(product_, sxy_, CV_32F, box, cv::Point(-1, -1), false);
  std::vector<Candidate>& candidates = candidates_;
  candidates.clear();
  double strongest = 0;
  for (int y = half; y + half + 1 < b.rows; y += step) {
    for (int x = half; x + half + 1 < b.cols; x += step) {
      const cv::Point2f p(static_cast<float>(x), static_cast<float>(y));
      if (!UsableWindow(level.valid_sum, p, w)) continue;
      const double a = sxx_.at<float>(y, x), c = syy_.at<float>(y, x), d = sxy_.at<float>(y, x);
      const double response = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + d * d);
      candidates.push_back({response, p});
      strongest = std::max(strongest, response);
    }
  }
  const double floor = options_.corner_quality() * strongest;
  candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                  [&](const Candidate& c) { return !(c.response > floor && c.response > 0); }),
                   candidates.end());
  const int max_patches = static_cast<int>(options_.max_corners());
  if (static_cast<int>(candidates.size()) > max_patches) {
    std::nth_element(candidates.begin(), candidates.begin() + max_patches, candidates.end(),
                     [](const Candidate& a, const Candidate& c) { return a.response > c.response; });
    candidates.resize(static_cast<size_t>(max_patches));
  }
  patches_.clear();
  for (const Candidate& c : candidates) patches_.push_back(c.p);
}

FlowResult FlowEgoMotion::Track(const Level& current, double res, const cv::Point2f& seed_px) const {
  FlowResult result;
  result.patches = static_cast<int>(patches_.size());
  const int w = static_cast<int>(options_.window_px());
  const int min_inliers = static_cast<int>(options_.min_inliers());
  std::vector<cv::Point2f> next(patches_.size());
  for (size_t i = 0; i < next.size(); ++i) next[i] = patches_[i] + seed_px;
  std::vector<uint8_t> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_.pyramid, current.pyramid, patches_, next, status, error, cv::Size(w, w),
                           static_cast<int>(options_.pyramid_levels()),
                           cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 0.03),
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<double> fx, fy;
  fx.reserve(next.size());
  fy.reserve(next.size());
  for (size_t i = 0; i < next.size(); ++i) {
    // The patch must land on usable ground too (not on a spear that moved over it, not out of
    // the covered ground).
    if (!status[i] || !UsableWindow(current.valid_sum, next[i], w)) continue;
    fx.push_back(next[i].x - patches_[i].x);
    fy.push_back(next[i].y - patches_[i].y);
  }
  result.tracked = static_cast<int>(fx.size());
  if (result.tracked < min_inliers) {
    result.failure = "only " + std::to_string(result.tracked) + " of " + std::to_string(result.patches) +
                     " patches tracked onto usable ground";
    return result;
  }
  // Median first (robust to patches on what moves otherwise: a spear's rim, a weed), then the
  // mean and scatter of those near it.
  std::vector<double> sx = fx, sy = fy;
  const double mx = Median(sx), my = Median(sy);
  const double t2 = options_.inlier_threshold_px() * options_.inlier_threshold_px();
  std::vector<Eigen::Vector2d> inliers;
  inliers.reserve(fx.size());
  for (size_t i = 0; i < fx.size(); ++i) {
    const double dx = fx[i] - mx, dy = fy[i] - my;
    if (dx * dx + dy * dy <= t2) inliers.emplace_back(fx[i], fy[i]);
  }
  result.inliers = static_cast<int>(inliers.size());
  if (result.inliers < min_inliers) {
    result.failure = "only " + std::to_string(result.inliers) + " of " + std::to_string(result.tracked) +
                     " tracked patches agree on one motion";
    return result;
  }
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& f : inliers) sum += f;
  const Eigen::Vector2d mean = sum / result.inliers;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& f : inliers) scatter += (f - mean) * (f - mean).transpose();
  // Standard error of the mean, inflated for the patches' shared errors, in metres; the floor
  // covers what averaging cannot remove (a slightly tilted ground).
  const double scale = res * options_.working_scale();
  const double inflation2 = options_.sigma_inflation() * options_.sigma_inflation();
  const Eigen::Matrix2d cov_px = scatter * inflation2 / (static_cast<double>(result.inliers) * (result.inliers - 1));
  result.ok = true;
  // Ground points move against the rig: a rig translation d shifts the image by -d.
  result.motion.translation_m = -mean * scale;
  result.motion.covariance_m2 =
      cov_px * scale * scale + Eigen::Matrix2d::Identity() * options_.min_sigma_m() * options_.min_sigma_m();
  return result;
}

std::optional<cv::Point2f> FlowEgoMotion::PhaseCorrelate(const Level& current) const {
  if (previous_.band.size() != current.band.size()) return std::nullopt;
  cv::Mat window;
  cv::createHanningWindow(window, current.band.size(), CV_32F);
  double response = 0;
  const cv::Point2d shift = cv::phaseCorrelate(previous_.band, current.band, window, &response);
  if (!(response > 0.05)) return std::nullopt;
  return cv::Point2f(static_cast<float>(shift.x), static_cast<float>(shift.y));
}

namespace {

void CheckImage(const GroundImage& current, const config::EgoMotionConfig& options) {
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
  const int s = static_cast<int>(options.working_scale());
  const int min_side = static_cast<int>(options.window_px()) + 2;
  if (image.cols / s < min_side || image.rows / s < min_side) {
    std::ostringstream out;
    out << "FlowEgoMotion: the ground image (" << image.cols << "x" << image.rows << " px) is too small for a "
        << options.window_px() << " px window at 1/" << s << " scale";
    throw std::invalid_argument(out.str());
  }
}

}  // namespace

void FlowEgoMotion::RestorePrevious(const GroundImage& previous) {
  CheckImage(previous, options_);
  previous.image.copyTo(previous_image_.image);
  previous_image_.grid = previous.grid;
  Prepare(previous_image_.image, previous_);
  ChoosePatches(previous_);
  previous_grid_ = previous.grid;
  have_previous_ = true;
}

FlowResult FlowEgoMotion::Update(const GroundImage& current, const Eigen::Vector2d& predicted_translation_m) {
  CheckImage(current, options_);
  const cv::Mat& image = current.image;
  Prepare(image, current_);
  const double res = current.grid.resolution_m_per_px;
  FlowResult result;
  if (!have_previous_ || !SameGrid(previous_grid_, current.grid)) {
    result.failure = "no previous ground image on the same grid";
  } else if (patches_.empty()) {
    result.failure = "no textured patch in the previous ground image (no texture)";
  } else {
    const double scale = res * options_.working_scale();
    const cv::Point2f predicted_px(static_cast<float>(-predicted_translation_m.x() / scale),
                                   static_cast<float>(-predicted_translation_m.y() / scale));
    result = Track(current_, res, predicted_px);
    if (!result.ok) {
      // LK seeded too far off (a jolt, no speed known yet): a global phase correlation of the
      // two working levels gives a seed within a pixel or two, then LK again.
      const std::optional<cv::Point2f> coarse = PhaseCorrelate(current_);
      if (coarse) {
        FlowResult retry = Track(current_, res, *coarse);
        if (retry.ok) {
          retry.used_phase_correlation = true;
          result = retry;
        } else {
          result.failure += "; after phase correlation: " + retry.failure;
        }
      }
    }
  }

  std::swap(previous_, current_);
  ChoosePatches(previous_);
  previous_grid_ = current.grid;
  have_previous_ = true;
  image.copyTo(previous_image_.image);
  previous_image_.grid = current.grid;
  return result;
}

OdometryGate::OdometryGate(double chi2, int window_steps) : chi2_(chi2), window_steps_(static_cast<size_t>(window_steps)) {
  if (!(chi2 > 0) || window_steps < 1) {
    throw std::invalid_argument("OdometryGate: chi2 must be > 0 and window_steps >= 1");
  }
}

bool OdometryGate::Reject(const PlanarMotion& flow, const PlanarMotion& odometry) {
  pairs_.emplace_back(flow.translation_m - odometry.translation_m, flow.covariance_m2 + odometry.covariance_m2);
  if (pairs_.size() > window_steps_) pairs_.pop_front();
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
  for (const auto& [difference, covariance] : pairs_) {
    d += difference;
    c += covariance;
  }
  return d.dot(c.ldlt().solve(d)) > chi2_;
}

void OdometryGate::Restore(std::deque<Pair> pairs) {
  if (pairs.size() > window_steps_) {
    throw std::invalid_argument("OdometryGate: " + std::to_string(pairs.size()) + " pairs for a window of " +
                                std::to_string(window_steps_));
  }
  pairs_ = std::move(pairs);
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
