#include "camera_node/ground_warp.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace asparagus::camera {
namespace {

constexpr float kUnseen = -1000.f;  // map position outside any image: remap yields the border 0

}  // namespace

std::shared_ptr<const GroundWarp> GroundWarp::Build(const CameraCalibration& calibration,
                                                    const GroundGrid& region, int map_binning) {
  const CameraModel& m = calibration.model;
  const std::string who = "ground warp of camera '" + calibration.camera_id + "': ";
  if (m.width_px <= 0 || m.height_px <= 0 || m.fx_px <= 0 || m.fy_px <= 0)
    throw std::invalid_argument(who + "camera model needs a positive size and focal length");
  if (region.width_px <= 0 || region.height_px <= 0 || region.resolution_m_per_px <= 0)
    throw std::invalid_argument(who + "ground region needs a positive size and resolution");
  if (map_binning != 1 && map_binning != 2)
    throw std::invalid_argument(who + "map binning must be 1 or 2, is " +
                                std::to_string(map_binning));
  if (m.width_px % map_binning != 0 || m.height_px % map_binning != 0)
    throw std::invalid_argument(who + "image size not divisible by the map binning");

  std::shared_ptr<GroundWarp> warp(new GroundWarp);
  warp->calibration_ = calibration;
  warp->map_binning_ = map_binning;
  warp->map_width_ = m.width_px / map_binning;
  warp->map_height_ = m.height_px / map_binning;
  warp->H_ = GroundToImageHomography(m.K(), calibration.T_rig_cam);

  // The distortion polynomial folds back far outside the image; only points whose undistorted
  // radius is within that of the image corners can be seen.
  double max_radius2 = 0;
  for (const double x : {-0.5, m.width_px - 0.5})
    for (const double y : {-0.5, m.height_px - 0.5})
      max_radius2 = std::max(max_radius2,
                             m.Undistort({(x - m.cx_px) / m.fx_px, (y - m.cy_px) / m.fy_px})
                                 .squaredNorm());
  warp->max_radius2_ = max_radius2 * 1.05;

  // The visible part of the region: coarse scan, widened by the step, then exact.
  constexpr int kStep = 4;
  int u0 = region.width_px, v0 = region.height_px, u1 = -1, v1 = -1;
  for (int v = 0; v < region.height_px + kStep; v += kStep)
    for (int u = 0; u < region.width_px + kStep; u += kStep) {
      const int uc = std::min(u, region.width_px - 1), vc = std::min(v, region.height_px - 1);
      if (!warp->Project(region.ToGround({uc, vc}))) continue;
      u0 = std::min(u0, uc), v0 = std::min(v0, vc), u1 = std::max(u1, uc), v1 = std::max(v1, vc);
    }
  if (u1 < 0) throw std::invalid_argument(who + "the camera sees none of the ground region");
  u0 = std::max(0, u0 - kStep), v0 = std::max(0, v0 - kStep);
  u1 = std::min(region.width_px - 1, u1 + kStep), v1 = std::min(region.height_px - 1, v1 + kStep);

  cv::Mat positions(v1 - v0 + 1, u1 - u0 + 1, CV_32FC2, cv::Scalar(kUnseen, kUnseen));
  int tu0 = u1 + 1, tv0 = v1 + 1, tu1 = -1, tv1 = -1;
  for (int v = v0; v <= v1; ++v) {
    auto* row = positions.ptr<cv::Vec2f>(v - v0);
    for (int u = u0; u <= u1; ++u) {
      const auto p = warp->Project(region.ToGround({u, v}));
      if (!p) continue;
      row[u - u0] = cv::Vec2f(static_cast<float>(p->x()), static_cast<float>(p->y()));
      tu0 = std::min(tu0, u), tv0 = std::min(tv0, v), tu1 = std::max(tu1, u), tv1 = std::max(tv1, v);
    }
  }
  const cv::Mat tight =
      positions(cv::Rect(tu0 - u0, tv0 - v0, tu1 - tu0 + 1, tv1 - tv0 + 1)).clone();
  warp->tile_grid_ = region;
  warp->tile_grid_.origin_x_m = region.origin_x_m + tu0 * region.resolution_m_per_px;
  warp->tile_grid_.origin_y_m = region.origin_y_m + tv0 * region.resolution_m_per_px;
  warp->tile_grid_.width_px = tight.cols;
  warp->tile_grid_.height_px = tight.rows;
  cv::convertMaps(tight, cv::noArray(), warp->xy_, warp->fraction_, CV_16SC2);
  return warp;
}

std::optional<Eigen::Vector2d> GroundWarp::Project(const Eigen::Vector2d& g) const {
  const Eigen::Vector3d h = H_ * Eigen::Vector3d(g.x(), g.y(), 1);
  // H's last row is that of T_cam_rig times K's (0, 0, 1): h.z is the depth.
  if (h.z() <= 1e-9) return std::nullopt;
  const CameraModel& m = calibration_.model;
  const Eigen::Vector2d n((h.x() / h.z() - m.cx_px) / m.fx_px, (h.y() / h.z() - m.cy_px) / m.fy_px);
  if (n.squaredNorm() > max_radius2_) return std::nullopt;
  const Eigen::Vector2d d = m.Distort(n);
  const Eigen::Vector2d pixel(m.fx_px * d.x() + m.cx_px, m.fy_px * d.y() + m.cy_px);
  if (!m.InImage(pixel)) return std::nullopt;
  // Binned pixel x covers full pixels b x .. b x + b - 1: its centre is at b x + (b - 1) / 2.
  const double offset = (map_binning_ - 1) / 2.0;
  return Eigen::Vector2d((pixel.x() - offset) / map_binning_, (pixel.y() - offset) / map_binning_);
}

std::optional<Eigen::Vector2d> GroundWarp::MapPosition(int u, int v) const {
  if (u < 0 || v < 0 || u >= xy_.cols || v >= xy_.rows) return std::nullopt;
  const cv::Vec2s xy = xy_.at<cv::Vec2s>(v, u);
  if (xy[0] <= kUnseen / 2) return std::nullopt;
  const int f = fraction_.at<uint16_t>(v, u);
  return Eigen::Vector2d(xy[0] + (f % cv::INTER_TAB_SIZE) / double(cv::INTER_TAB_SIZE),
                         xy[1] + (f / cv::INTER_TAB_SIZE) / double(cv::INTER_TAB_SIZE));
}

void GroundWarp::Apply(const cv::Mat& map, cv::Mat& tile) const {
  if (map.type() != CV_8UC1 || map.cols != map_width_ || map.rows != map_height_)
    throw std::invalid_argument("ground warp of camera '" + calibration_.camera_id +
                                "': map of " + std::to_string(map.cols) + "x" +
                                std::to_string(map.rows) + " type " + std::to_string(map.type()) +
                                ", expected " + std::to_string(map_width_) + "x" +
                                std::to_string(map_height_) + " CV_8UC1");
  cv::remap(map, tile, xy_, fraction_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
}

}  // namespace asparagus::camera
