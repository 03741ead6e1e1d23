#include "camera_node/camera_pipeline.h"

#include <stdexcept>
#include <string>
#include <utility>

#include "common/frame_decode.h"
#include "common/rig.h"

namespace asparagus::camera {

CameraCalibration NominalCalibration(const config::Rig& rig, const std::string& camera_id) {
  for (const auto& camera : rig.camera()) {
    if (camera.id() != camera_id) continue;
    CameraCalibration c;
    c.camera_id = camera_id;
    c.model = ToCameraModel(camera);
    c.T_rig_cam = ToPose(camera.t_rig_cam());
    c.calibration_version = 0;
    return c;
  }
  throw std::invalid_argument("rig has no camera '" + camera_id + "'");
}

CameraPipeline::CameraPipeline(ProbabilityMapper mapper, std::shared_ptr<const GroundWarp> warp)
    : mapper_(std::move(mapper)) {
  SetWarp(std::move(warp));
}

void CameraPipeline::SetWarp(std::shared_ptr<const GroundWarp> warp, TimeNs apply_from_ns) {
  if (!warp) throw std::invalid_argument("CameraPipeline: null ground warp");
  if (warp->map_binning() != kMapBinning)
    throw std::invalid_argument("CameraPipeline: ground warp built for binning " +
                                std::to_string(warp->map_binning()) + ", needs " +
                                std::to_string(kMapBinning));
  const std::lock_guard<std::mutex> lock(warp_mutex_);
  if (!warp_) {
    warp_ = std::move(warp);
    return;
  }
  next_warp_ = std::move(warp);
  next_from_ns_ = apply_from_ns;
}

std::shared_ptr<const GroundWarp> CameraPipeline::warp() const {
  const std::lock_guard<std::mutex> lock(warp_mutex_);
  return warp_;
}

std::shared_ptr<const GroundWarp> CameraPipeline::WarpFor(TimeNs stamp_ns) {
  const std::lock_guard<std::mutex> lock(warp_mutex_);
  if (next_warp_ && stamp_ns >= next_from_ns_) warp_ = std::move(next_warp_);
  return warp_;
}

void CameraPipeline::Process(const Frame& frame, GroundTile* tile) {
  const std::shared_ptr<const GroundWarp> warp = WarpFor(frame.trigger_stamp_ns);
  const CameraCalibration& calibration = warp->calibration();
  if (frame.camera_id != calibration.camera_id)
    throw std::invalid_argument("frame of camera '" + frame.camera_id +
                                "' given to the pipeline of camera '" + calibration.camera_id + "'");
  if (frame.raw.cols != calibration.model.width_px || frame.raw.rows != calibration.model.height_px)
    throw std::invalid_argument(
        "camera '" + frame.camera_id + "' frame " + std::to_string(frame.frame_index) + " is " +
        std::to_string(frame.raw.cols) + "x" + std::to_string(frame.raw.rows) +
        ", the calibration is for " + std::to_string(calibration.model.width_px) + "x" +
        std::to_string(calibration.model.height_px));
  // One spare row lets the warp's vector gathers read past the last pixel.
  const int map_rows = frame.raw.rows / kMapBinning, map_cols = frame.raw.cols / kMapBinning;
  if (map_storage_.rows != map_rows + 1 || map_storage_.cols != map_cols) {
    map_storage_.create(map_rows + 1, map_cols, CV_8UC1);
    map_ = map_storage_.rowRange(0, map_rows);
  }
  mapper_.Compute(frame, map_);
  tile->camera_id = frame.camera_id;
  tile->trigger_stamp_ns = frame.trigger_stamp_ns;
  tile->frame_index = frame.frame_index;
  tile->calibration_version = calibration.calibration_version;
  tile->grid = warp->tile_grid();
  tile->camera_position_rig = warp->camera_position_rig();
  tile->footprint = warp->footprint();
  tile->working_threshold = static_cast<uint8_t>(mapper_.working_threshold());
  warp->Apply(map_, tile->probability);
}

}  // namespace asparagus::camera
