// Paper procedure 2: the backward warp of a probability map onto the ground plane.
//
// With P = K T_cam_rig and H = [p1 p2 p4] (common/geometry.h GroundToImageHomography), each tile
// pixel's ground point maps to an undistorted pixel; the lens distortion is applied to that
// point, so one remap resamples the distorted map directly and each tile pixel is computed once.
// The maps are precomputed per calibration: build a new GroundWarp off the frame loop when the
// calibration changes and swap it in (CameraPipeline::SetWarp).
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "common/rig_calibration.h"

namespace asparagus::camera {

class GroundWarp {
 public:
  // Builds the maps for the map image of `map_binning` (1: full resolution; 2: the binned map of
  // ProbabilityMapper::Compute) onto the part of `region` the camera sees: the smallest
  // rectangle of region pixels (same origin lattice and resolution) holding every region pixel
  // whose ground point is in front of the camera and inside its image. Throws
  // std::invalid_argument on a bad model or region, or when the camera sees none of the region.
  // Takes tens of milliseconds for a megapixel tile: call it off the frame loop.
  static std::shared_ptr<const GroundWarp> Build(const CameraCalibration& calibration,
                                                 const GroundGrid& region, int map_binning);

  // Resamples `map` (CV_8UC1, the camera's size / map_binning) bilinearly into `tile`
  // (CV_8UC1, tile_grid() size); pixels the camera does not see are 0. Throws
  // std::invalid_argument on a map of the wrong size or type.
  void Apply(const cv::Mat& map, cv::Mat& tile) const;

  const CameraCalibration& calibration() const { return calibration_; }
  const GroundGrid& tile_grid() const { return tile_grid_; }
  int map_binning() const { return map_binning_; }
  // The map-image position (pixel centres at integers) that tile pixel (u, v) samples; nullopt
  // where the camera does not see it. For tests and diagnostics.
  std::optional<Eigen::Vector2d> MapPosition(int u, int v) const;
  // The tile pixels the camera sees (the rest of the tile is 0 for want of sight).
  const TileFootprint& footprint() const { return footprint_; }
  // Camera optical centre in the rig frame, metres.
  Eigen::Vector3d camera_position_rig() const { return calibration_.T_rig_cam.translation(); }

 private:
  GroundWarp() = default;
  // The map-image position of a rig-frame ground point; nullopt when behind the camera or
  // outside the image.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector2d& ground_m) const;

  CameraCalibration calibration_;
  GroundGrid tile_grid_;
  TileFootprint footprint_;
  int map_binning_ = 2;
  int map_width_ = 0, map_height_ = 0;
  double max_radius2_ = 0;  // squared undistorted radius beyond which nothing is seen
  Eigen::Matrix3d H_;  // ground (x, y, 1) -> homogeneous undistorted full-resolution pixel
  // Bilinear sampling, precomputed: tile row v's visible pixels u0..u1-1 read map pixel
  // offset_[i] (top-left of the 2x2 neighbourhood) with weights fx, fy in 1/32 px packed as
  // weight_[i] = fx | fy << 8, i running from first. Pixels outside every span are 0.
  struct Span {
    int v, u0, u1;
    size_t first;
  };
  std::vector<Span> spans_;
  std::vector<int32_t> offset_;
  std::vector<uint16_t> weight_;
};

}  // namespace asparagus::camera
