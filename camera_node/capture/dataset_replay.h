// Frames of one camera from a dataset in the simulator's format (sim/README.md).
#pragma once

#include <string>
#include <vector>

#include "camera_node/capture/capture.h"

namespace asparagus::camera {

// Replays a dataset (sim/README.md's format, read by sim::ReadDataset) frame by frame: <dir>/<camera.id>/%06d.png
// of each row of <dir>/frames.csv, each frame carrying the row's
// trigger_stamp_ns and frame_index. With realtime, frame i is handed out (first Next call) +
// (stamp_i - stamp_0) after the first; otherwise as fast as Next is called. A row without a PNG is
// a frame the camera dropped (counted, skipped).
class DatasetReplay : public FrameSource {
 public:
  // Throws asparagus::ConfigError naming the file and line when the dataset is missing or malformed.
  DatasetReplay(const config::Camera& camera, const std::string& dir, bool realtime);

  // A PNG that cannot be read or does not match the camera's size and pixel format is fatal
  // (state kFailed, last_error names the file).
  std::optional<Frame> Next(TimeNs timeout_ns) override;
  CaptureStatus Status() const override { return status_; }

 private:
  struct Row {
    int64_t frame_index;
    TimeNs trigger_stamp_ns;
    std::string png;  // empty: dropped
  };
  const config::Camera camera_;
  const bool realtime_;
  std::vector<Row> rows_;
  size_t next_ = 0;
  TimeNs start_ns_ = -1;
  CaptureStatus status_;
};

}  // namespace asparagus::camera
