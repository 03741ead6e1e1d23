// Frame to tile: decode, probability map and ground warp of one camera, the camera library's
// entry point (no DDS, no files, no clock).
#pragma once

#include <opencv2/core/mat.hpp>

#include <memory>
#include <mutex>

#include "common/frame.h"
#include "camera_node/ground_warp.h"
#include "camera_node/probability_map.h"
#include "common/ground_tile.h"

namespace asparagus::camera {

// The map is computed on the 2x2-binned image (decode.h): at the paper's 1 mm per tile pixel a
// binned pixel is already about as large on the ground, so full resolution would only cost time.
inline constexpr int kMapBinning = 2;

// The nominal calibration of one camera of a rig config; throws std::invalid_argument when the
// rig has no such camera.
CameraCalibration NominalCalibration(const config::Rig& rig, const std::string& camera_id);

class CameraPipeline {
 public:
  // `warp` must be built with kMapBinning for this camera.
  CameraPipeline(ProbabilityMapper mapper, std::shared_ptr<const GroundWarp> warp);

  // The tile of one frame into *tile (frame thread). Its buffers are reused: once they have this
  // camera's sizes a frame allocates nothing (camera_node/test/allocation_test.cc). Throws
  // std::invalid_argument on a malformed frame or one whose size or camera differs from the
  // calibration's.
  void Process(const Frame& frame, GroundTile* tile);

  // Swaps in a warp built for a new calibration, for the frames stamped `apply_from_ns` and later
  // (RigCalibration.apply_from; 0: the next frame); safe from any thread while Process runs.
  // Build it with GroundWarp::Build off the frame loop. A newer warp replaces one still waiting.
  void SetWarp(std::shared_ptr<const GroundWarp> warp, TimeNs apply_from_ns = 0);
  std::shared_ptr<const GroundWarp> warp() const;

  // The binned probability map of the last frame (for features and diagnostics).
  const cv::Mat& last_map() const { return map_; }
  ProbabilityMapper& mapper() { return mapper_; }

 private:
  // The warp of a frame stamped `stamp_ns`: the waiting one once its time has come.
  std::shared_ptr<const GroundWarp> WarpFor(TimeNs stamp_ns);

  ProbabilityMapper mapper_;
  mutable std::mutex warp_mutex_;  // held only to copy the pointers
  std::shared_ptr<const GroundWarp> warp_;
  std::shared_ptr<const GroundWarp> next_warp_;  // from next_from_ns_ on
  TimeNs next_from_ns_ = 0;
  cv::Mat map_storage_, map_;
};

}  // namespace asparagus::camera
