// Datasets on disk in the format of sim/README.md: rig.pbtxt, frames.csv, truth.pbtxt and one
// PNG folder per camera; the one reader of the format (any renderer's, a recording's). It does
// files (the simulator does not); the writer is sim/dataset_writer.h.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "common/time.h"
#include "sim/sim.pb.h"

namespace asparagus::sim {

struct DatasetRow {
  int64_t frame_index = 0;
  TimeNs trigger_stamp_ns = 0;
  Pose3 T_field_rig = Pose3::Identity();
  uint32_t delivered_mask = 0;  // bit i: camera i (rig order) delivered
};

struct Dataset {
  std::string dir;
  config::Rig rig;
  truth::Truth truth;  // empty when the dataset has no truth.pbtxt
  std::vector<DatasetRow> rows;
};

// Reads rig.pbtxt (checked as any rig file), frames.csv and truth.pbtxt (optional). Throws
// asparagus::ConfigError listing every problem, each naming the file (and line): a missing file, a
// frames.csv without a needed column, a cell that is not a number, stamps or frame indices that do
// not increase, a pose that is not one, a truth file that does not parse.
Dataset ReadDataset(const std::string& dir);
// frames.csv alone (as ReadDataset checks it, but for the delivered masks' camera count).
std::vector<DatasetRow> ReadFramesCsv(const std::string& dir);
// The same from the file's text; `source` names it in the problems (a path).
std::vector<DatasetRow> ParseFramesCsv(const std::string& text, const std::string& source);

struct PngHeader {
  uint32_t width_px = 0;
  uint32_t height_px = 0;
  int bit_depth = 0;
  int colour_type = 0;  // PNG's: 0 grey, 2 RGB, ...
};
// The IHDR of a PNG from the file's first bytes (26 are read), or nullopt when they are not a
// PNG's (CheckDataset's check of the frames without decoding them).
std::optional<PngHeader> ReadPngHeader(std::string_view bytes);
// ReadDataset, then what a run needs beyond it: a truth with objects and the rig's pose at every
// frame, the PNG of every delivered frame with the rig's size and channels (from its header), and
// every camera seeing part of the ground region. Throws asparagus::ConfigError listing every problem.
void CheckDataset(const std::string& dir);

// <dir>/<camera_id>/%06d.png and <dir>/<camera_id>/labels/%06d.png.
std::string FramePath(const std::string& dir, const std::string& camera_id, int64_t frame_index);
std::string LabelPath(const std::string& dir, const std::string& camera_id, int64_t frame_index);

// The frame as the camera sent it (CV_8UC1 for BAYER_RG8 and MONO8, CV_8UC3 in R, G, B order for
// RGB8), or an empty Mat when the PNG does not exist (dropped frame). Throws std::runtime_error
// for an unreadable PNG or one whose size or channels do not match the rig's camera.
cv::Mat ReadFrameImage(const Dataset& dataset, int camera, int64_t frame_index);
// CV_16UC1 label image, or empty when absent.
cv::Mat ReadLabelImage(const Dataset& dataset, int camera, int64_t frame_index);

}  // namespace asparagus::sim
