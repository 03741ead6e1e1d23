// The simulator's writer of datasets in the format of sim/README.md (sim/dataset.h reads them).
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "common/config/rig.pb.h"
#include "sim/dataset.h"
#include "sim/motion.h"
#include "sim/render.h"
#include "sim/sim.pb.h"

namespace asparagus::sim {

// Writes a dataset frame by frame. Errors (cannot create or write a file) throw
// std::runtime_error naming the path.
class DatasetWriter {
 public:
  // Creates `dir` and a folder per camera (and labels/ when `labels`), writes rig.pbtxt with
  // every camera's source set to dataset { path: "." realtime: true }, opens frames.csv.
  DatasetWriter(const std::string& dir, const config::Rig& rig, bool labels);
  // Writes the delivered cameras' PNGs (images in rig order; an empty raw is a dropped frame, and
  // writes no PNG) and the frame's row of frames.csv.
  void WriteFrame(const FrameState& frame, const std::vector<CameraImage>& images);
  // Writes truth.pbtxt and flushes frames.csv.
  void Finish(const truth::Truth& truth);

 private:
  std::string dir_;
  config::Rig rig_;
  bool labels_;
  std::ofstream csv_;
};

}  // namespace asparagus::sim
