// The simulator's default rig: N cameras on an arc around one patch of ground, as in the paper.
#pragma once

#include <string>

#include "common/config/rig.pb.h"

namespace asparagus::sim {

struct RigOptions {
  int num_cameras = 3;  // 1..16
  int width_px = 2048;
  int height_px = 1536;
  double frame_rate_hz = 55;
  config::PixelFormat pixel_format = config::BAYER_RG8;
  // Height of the optical centres above the ground.
  double camera_height_m = 0.6;
  // Horizontal distance of the optical centres from the patch centre (the rig origin).
  double arc_radius_m = 0.45;
  // Azimuth (rig frame, from +x toward +y) of the middle of the arc, and between neighbouring
  // cameras: the viewing directions of neighbours differ by this much (the paper: 30-90 deg).
  // More cameras than the circle holds at this step (num_cameras * arc_step_deg > 360) stand
  // 360 / num_cameras apart instead, none on another.
  double arc_center_deg = -90;
  double arc_step_deg = 60;
  // Lens distortion k1, k2, p1, p2, k3 (the same lens on every camera).
  double k1 = -0.08, k2 = 0.03, p1 = 4e-4, p2 = -3e-4, k3 = 0;
  // The common ground patch (rig frame, centred on the origin) and its sampling. The focal length
  // (the same lens on every camera) is the longest at which every camera sees the central
  // `full_view_fraction` of the patch (of each side) whole, with margin_px_fraction of the image
  // half-size to spare; the rest of the patch is seen by some of the cameras. Seeing all of it from
  // every camera would take a lens of over 120 degrees.
  double region_length_x_m = 1.0;
  double region_width_y_m = 0.8;
  double resolution_m_per_px = 0.001;
  // The ground tiles reach this far beyond the patch (config::GroundRegion::tile_margin_m).
  double tile_margin_m = 0.1;
  double full_view_fraction = 0.6;
  double margin_px_fraction = 0.03;
  // Harvest window and cutter (the paper: 20-25 cm, cut 2 cm above the ground).
  double harvest_min_m = 0.20;
  double harvest_max_m = 0.25;
  double cutter_x_m = -0.8;
  double cut_height_m = 0.02;
  double cycle_time_s = 0.3;
  // Camera ids are `<id_prefix><index>`; every camera's source is dataset { path: dataset_path }.
  std::string id_prefix = "cam";
  std::string dataset_path = ".";

  // Empty when usable, otherwise every problem, one per line.
  std::string Problems() const;
};

// The rig: cameras cam0..camN-1 on the arc, looking at the patch centre, with pinhole intrinsics
// and the options' distortion; passes asparagus::CheckRig. Throws std::invalid_argument naming
// the problem for unusable options.
config::Rig DefaultRig(const RigOptions& options = {});

}  // namespace asparagus::sim
