// The fusion library's data: the cameras' ground tiles going in, the spear hypotheses coming out
// (paper section 3.2, procedure 3). Frames: rig (common/FRAMES.md; z = 0 is the ground).
#pragma once

#include <opencv2/core/mat.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/geometry.h"
#include "common/ground_tile.h"
#include "common/hypothesis.h"
#include "common/time.h"

namespace asparagus::fusion {

// One camera's arm of a chicken foot: a blob of its tile with its moments (paper: area A,
// centroid c, eccentricity e, least-squares line). Positions rig frame, metres.
struct Arm {
  int camera = 0;  // index into the instant's tiles
  // The camera's optical centre, rig frame, metres (its tile's camera_position_rig).
  Eigen::Vector3d camera_rig = Eigen::Vector3d::Zero();
  double area_m2 = 0;
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();
  // Unit direction of the least-squares line, pointing away from the camera's nadir.
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();
  // Angle of `axis` from +x toward +y, radians.
  double orientation_rad = 0;
  double eccentricity = 0;
  // Signed extent of the blob along `axis` from the centroid (near < 0 < far), metres.
  double near_m = 0;
  double far_m = 0;
  // The blob touches the border of what its camera sees (its tile's footprint): its far end (so
  // its length) may be cut off.
  bool truncated = false;
  // Mean width, metres: area over the extent along the line, the tip walk included (over the
  // thresholded extent alone it tells weed tufts from spears worse: docs/notes/fusion_node.md).
  double width_m = 0;
  // Mean width over the thresholded extent (where the area and the spread come from, the walked
  // tip not included) over the width a solid strip of the blob's second moment across its line
  // has (sqrt(12) sigma_minor): ~1 for a spear's arm, low for a sparse fan of weed blades.
  double solidity = 0;
  // Paper's blob score S = |1 - (e + A / mu_A) / 2| (0 best).
  double score = 0;
  // Angle between `axis` and the ray from the camera's nadir through the centroid, radians.
  double ray_angle_rad = 0;
  // Variance of `axis`'s direction, rad^2: the line fit's, narrowed by the upright prior when
  // the arm agrees with it.
  double angle_variance_rad2 = 0;
  // Passes the per-arm gates (size, width, ray angle, score); only these form hypotheses.
  bool usable = false;
  // One of the two lines of a blob that holds two spears' arms side by side (a clump): the index
  // of the whole blob's arm, which a hypothesis cannot share with either; -1 for a whole blob.
  int split_from = -1;
  // The blob holds this arm and, beyond it, another object's end to end: its line is its near
  // part's (HypothesisOptions::near_part_length_m), and its far end is not this arm's.
  bool end_merged = false;
  // Not a blob: camera `camera`'s line through another camera's arm's base, fitted to a window of
  // the blob there (HypothesisOptions::window_length_m); never usable on its own.
  bool window = false;
};

// An upright (or leaning) spear's base found from the arms of two or more cameras: the contract
// (common/hypothesis.h: base, stem length, score, cameras), and what fusion knows beside it.
struct Hypothesis : asparagus::Hypothesis {
  // Height of the apex above the ground from the arms' lengths (h_i = l_i z_i / (d_i + l_i),
  // inverse-variance combined), metres, and its variance, m^2.
  double height_m = 0;
  double height_variance_m2 = 0;
  // Apex triangulated from the arms' far ends (rig frame, metres); the stem length runs from the
  // base to it (the height along the stem of a leaning spear). Its variance comes from the apex's
  // rays when two or more meet; with one, from the height's and the unseen lean's.
  Eigen::Vector3d tip_rig = Eigen::Vector3d::Zero();
  // Paper's length t statistic.
  double length_t = 0;
  // The arms (indices into FusionResult::arms). The score leaves out an end-merged blob's beside
  // an arm that is not end-merged (its size is also a farther object's).
  std::vector<int> arms;
};

// Why tiles were dropped; cumulative over a TileSynchroniser's life.
struct SyncCounters {
  uint64_t accepted = 0;
  uint64_t late = 0;          // stamp of an instant already fused, or older
  uint64_t duplicate = 0;     // a second tile of the same camera and instant
  uint64_t out_of_order = 0;  // older than that camera's previous tile
  uint64_t unknown_camera = 0;
  uint64_t wrong_size = 0;    // probability not CV_8UC1 of the grid's size (incl. data length),
                              // or a footprint that does not fit it
  uint64_t bad_geometry = 0;  // NaN/inf or non-positive numbers, grid off the region's lattice
  uint64_t unknown_calibration = 0;
  uint64_t instants_complete = 0;
  uint64_t instants_degraded = 0;  // fused with a camera missing
  uint64_t replayed = 0;  // of an instant published before a restart (SkipThrough); not dropped

  uint64_t dropped() const {
    return late + duplicate + out_of_order + unknown_camera + wrong_size + bad_geometry +
           unknown_calibration;
  }
};

// The tiles of one trigger instant, ready to fuse.
struct Instant {
  TimeNs stamp_ns = 0;
  std::vector<GroundTile> tiles;  // in the configured camera order, missing cameras left out
  std::vector<std::string> missing_cameras;
  // When the synchroniser got the instant's first tile (its clock, the node's monotonic one).
  TimeNs first_tile_ns = 0;
  bool degraded() const { return !missing_cameras.empty(); }
};

struct FusionResult {
  TimeNs stamp_ns = 0;
  std::vector<Hypothesis> hypotheses;
  // Degraded mode: cameras with no tile for this instant.
  std::vector<std::string> missing_cameras;
  // Every blob found, usable or not, the two lines of each blob split as a clump, and the window
  // lines (Arm::window, not blobs) (diagnostics, tests).
  std::vector<Arm> arms;
  // The paper's G: the saturating sum of the tiles over the whole region (CV_8UC1, region size);
  // empty unless requested.
  cv::Mat fused_image;
};

}  // namespace asparagus::fusion
