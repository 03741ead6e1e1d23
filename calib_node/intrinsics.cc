#include "calib_node/intrinsics.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace asparagus::calib {

Result<IntrinsicsEstimate> EstimateIntrinsics(const std::vector<cv::Mat>& images,
                                              const Chessboard& board,
                                              const IntrinsicsOptions& options) {
  using R = Result<IntrinsicsEstimate>;
  if (images.empty()) return R::Failure("no images");
  const cv::Size size = images.front().size();
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  std::vector<cv::Point3f> object;
  for (int r = 0; r < board.inner_rows; ++r) {
    for (int c = 0; c < board.inner_cols; ++c) {
      object.emplace_back(static_cast<float>(c * board.square_m), static_cast<float>(r * board.square_m), 0.f);
    }
  }
  std::vector<std::vector<cv::Point3f>> objects;
  std::vector<std::vector<cv::Point2f>> corners;
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].size() != size) {
      return R::Failure("image " + std::to_string(i) + " is " + std::to_string(images[i].cols) + "x" +
                        std::to_string(images[i].rows) + ", the first is " + std::to_string(size.width) +
                        "x" + std::to_string(size.height));
    }
    cv::Mat grey = images[i];
    if (grey.channels() == 3) cv::cvtColor(images[i], grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> found;
    if (!cv::findChessboardCorners(grey, pattern, found,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      continue;
    }
    cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    corners.push_back(found);
    objects.push_back(object);
  }
  if (corners.size() < 3) {
    return R::Failure("the " + std::to_string(board.inner_cols) + "x" + std::to_string(board.inner_rows) +
                      " board was found in " + std::to_string(corners.size()) + " of " +
                      std::to_string(images.size()) + " images (need 3)");
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const double rms = cv::calibrateCamera(objects, corners, size, K, dist, rvecs, tvecs,
                                       options.estimate_k3 ? 0 : cv::CALIB_FIX_K3);
  IntrinsicsEstimate out;
  out.model.width_px = size.width;
  out.model.height_px = size.height;
  out.model.fx_px = K.at<double>(0, 0);
  out.model.fy_px = K.at<double>(1, 1);
  out.model.cx_px = K.at<double>(0, 2);
  out.model.cy_px = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) out.model.distortion[static_cast<size_t>(i)] = dist.at<double>(i);
  out.rms_px = rms;
  out.views_used = static_cast<int>(corners.size());
  return out;
}

bool WriteIntrinsics(const IntrinsicsEstimate& e, const std::string& camera_id, config::Rig* rig) {
  for (config::Camera& camera : *rig->mutable_camera()) {
    if (camera.id() != camera_id) continue;
    camera.set_width_px(static_cast<uint32_t>(e.model.width_px));
    camera.set_height_px(static_cast<uint32_t>(e.model.height_px));
    config::Intrinsics* k = camera.mutable_intrinsics();
    k->set_fx_px(e.model.fx_px);
    k->set_fy_px(e.model.fy_px);
    k->set_cx_px(e.model.cx_px);
    k->set_cy_px(e.model.cy_px);
    k->clear_distortion();
    for (double d : e.model.distortion) k->add_distortion(d);
    return true;
  }
  return false;
}

}  // namespace asparagus::calib
