// Synthetic rig scenes for the calibration tests, until the simulator renders soil: ground points
// (a few elevated "spear" points) seen through CameraModel::Project with seeded pixel noise, each
// point carrying its own ORB-like descriptor with a few bits flipped per observation.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "calib_node/calib_node_config.pb.h"
#include "calib_node/calibration.h"
#include "common/features.h"
#include "common/config/rig.pb.h"
#include "common/geometry.h"

namespace asparagus::calib::test {

struct SceneOptions {
  int width_px = 1024;
  int height_px = 768;
  int num_instants = 4;
  double speed_m_per_s = 1.5;
  double feature_rate_hz = 5;  // instants of features per second
  double ground_points_per_m = 1500;  // along the travelled strip (1.1 m wide)
  int spear_points = 300;      // on spears 0.05..0.25 m tall
  int clutter_features = 60;   // per image, random descriptors (no 3D point)
  double pixel_noise_px = 0.3;
  int flipped_bits = 10;       // per observation, of 256
  uint32_t seed = 7;
  // The true rig's roll/pitch/heave wobble, period 4 instants (radians, metres).
  double wobble_rad = 0.003;
  double heave_m = 0.003;
  // Only spear points (no ground), for the bad-input test.
  bool spears_only = false;
  // Cameras that send nothing.
  std::vector<std::string> silent;
  // From instant `knock_instant` on, camera `knocked` is rotated by knock_deg and shifted by
  // knock_m (its true pose; the rig config is not told).
  std::string knocked;
  int knock_instant = -1;
  double knock_deg = 1.0;
  double knock_m = 0.005;
};

// The sim's default geometry: 3 cameras on an arc (radius 0.45 m, 0.6 m high, 60 deg apart)
// looking at the origin; the TRUE poses.
config::Rig TrueRig(int width_px = 1024, int height_px = 768);

// The true rig poses after the knock (for checking recovery).
std::vector<Pose3> KnockedPoses(const config::Rig& truth, const SceneOptions& options);

std::vector<InstantFeatures> MakeInstants(const config::Rig& truth, const SceneOptions& options);

// Options that the tests and the example config use.
config::CalibSolveOptions TestSolveOptions();

// Worst camera errors of `calibration` against true poses: position (m), rotation (rad); and the
// ground as each camera sees it: worst normal angle (rad) and height difference (m).
struct Errors {
  double position_m = 0, rotation_rad = 0, normal_rad = 0, height_m = 0;
};
Errors Compare(const Calibration& calibration, const config::Rig& truth,
               const std::vector<Pose3>* true_poses = nullptr);

}  // namespace asparagus::calib::test
