// Feature instants from the simulator's rendered images, for the calibration tests against
// simulator truth: a short sequence of a preset rendered at a modest size, ORB features extracted
// with asparagus::ExtractFeatures as camera_node does, and the true poses of every instant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "common/config/features.pb.h"
#include "common/config/rig.pb.h"
#include "common/features.h"
#include "common/geometry.h"
#include "sim/motion.h"

namespace asparagus::calib::test {

struct RenderedOptions {
  std::string preset = "lab";
  uint64_t seed = 1;
  // 1024 x 768 (half the sim's default sensor, 2 mm per pixel on the ground): a 3-camera instant
  // renders in about a second on one core, and ORB still finds soil texture everywhere.
  int width_px = 1024;
  int height_px = 768;
  int num_instants = 6;
  // Frames between feature instants at the rig's 55 Hz: 11 is 5 Hz, 0.3 m of travel at 1.5 m/s,
  // so that successive instants share 70 % of the 1 m patch.
  int frame_step = 11;
  double speed_mps = 1.5;
  std::vector<sim::Knock> knocks;
  // Keep only the keypoints that lie on an object (spear, weed...): the soil masked out.
  bool objects_only = false;
  // Cameras (rig index) whose features are never sent.
  std::vector<int> silent;
  // Keep at most this many keypoints per image (the strongest), -1: all.
  int max_keypoints = -1;
  bool keep_images = false;
  // BAYER_RG8 frames turned grey as camera_node does (demosaic, then RGB to grey), as in the
  // deployed system; else MONO8 renders of that grey (sharper: the sensor noise of every pixel
  // stays, where demosaicing averages it with the neighbours').
  bool bayer = false;
};

struct Rendered {
  config::Rig truth;  // the true nominal rig (poses before any knock)
  std::vector<InstantFeatures> instants;
  std::vector<std::vector<Pose3>> true_T_rig_cam;  // per instant, per camera (after knocks)
  std::vector<double> time_s;                      // of each instant since frame 0
  std::vector<Pose3> T_field_rig;                  // per instant
  std::vector<cv::Mat> images;                     // per instant and camera (rig order), when keep_images
};

// Renders the preset's frames 0, frame_step, 2 frame_step... and extracts their features.
Rendered RenderInstants(const RenderedOptions& options);

// The feature options of the deployed camera_node (deploy/config/camera_node.pbtxt).
config::CalibFeatureOptions DeployedFeatureOptions();

// The deployed calib_node solve options (deploy/config/calib_node.pbtxt) with the measured
// baseline of the truth's scale cameras.
config::CalibSolveOptions RenderedSolveOptions(const config::Rig& truth);

}  // namespace asparagus::calib::test
