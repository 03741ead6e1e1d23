#include "common/features.h"

#include <algorithm>
#include <opencv2/features2d.hpp>
#include <stdexcept>

namespace asparagus {

CameraFeatures ExtractFeatures(const cv::Mat& grey, const std::string& camera_id, TimeNs stamp_ns,
                               const config::CalibFeatureOptions& options) {
  if (grey.empty() || grey.type() != CV_8UC1) {
    throw std::invalid_argument("ExtractFeatures: camera " + camera_id +
                                ": need a non-empty 8-bit single-channel image");
  }
  const int cols = static_cast<int>(std::max(1u, options.grid_cols()));
  const int rows = static_cast<int>(std::max(1u, options.grid_rows()));
  const int max_keypoints = static_cast<int>(options.max_keypoints());
  // ORB keeps only its globally best keypoints; with a budget far above what is kept, weakly
  // textured cells keep theirs and the grid does the culling.
  auto orb = cv::ORB::create(100 * max_keypoints, 1.2f, static_cast<int>(options.pyramid_levels()),
                             31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                             static_cast<int>(options.fast_threshold()));
  std::vector<cv::KeyPoint> detected;
  orb->detect(grey, detected);

  std::vector<std::vector<cv::KeyPoint>> cells(static_cast<size_t>(cols * rows));
  for (const cv::KeyPoint& k : detected) {
    const int cx = std::clamp(static_cast<int>(k.pt.x * cols / grey.cols), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(k.pt.y * rows / grey.rows), 0, rows - 1);
    cells[static_cast<size_t>(cy * cols + cx)].push_back(k);
  }
  const size_t per_cell = static_cast<size_t>(std::max(1, max_keypoints / (cols * rows)));
  std::vector<cv::KeyPoint> kept;
  for (auto& cell : cells) {
    std::sort(cell.begin(), cell.end(),
              [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
    kept.insert(kept.end(), cell.begin(), cell.begin() + std::min(per_cell, cell.size()));
  }
  cv::Mat descriptors;
  orb->compute(grey, kept, descriptors);

  CameraFeatures out;
  out.camera_id = camera_id;
  out.stamp_ns = stamp_ns;
  out.image_width_px = grey.cols;
  out.image_height_px = grey.rows;
  out.keypoints.reserve(kept.size());
  for (const cv::KeyPoint& k : kept) {
    // OpenCV's keypoint coordinates already put pixel centres at integers.
    out.keypoints.push_back({k.pt.x, k.pt.y, k.size, static_cast<float>(k.angle * CV_PI / 180.0),
                             k.response});
  }
  out.descriptors = descriptors.empty() ? cv::Mat(0, 32, CV_8UC1) : descriptors;
  return out;
}

}  // namespace asparagus
