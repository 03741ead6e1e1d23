// Ground tiles rendered from exact geometry, for tests and the benchmark until (and besides) the
// simulator: a tile pixel is spear where the ray from the camera's optical centre to that ground
// point meets a stem before the ground. This is what camera_node's ground warp gives for a perfect
// probability map (the paper's chicken feet), without lens, blur or colour.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "fusion_node/fusion_types.h"

namespace asparagus::fusion::testing {

// A round stem along base -> tip (rig frame, metres) of constant radius, tapering to a point over
// its last `taper_m`.
struct Stem {
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  double radius_m = 0.006;
  double taper_m = 0.02;
};

struct RayCamera {
  std::string id;
  Eigen::Vector3d position_rig = Eigen::Vector3d::Zero();
};

// N cameras on an arc around the rig origin, as sim/rig.h's default rig (height 0.6 m, radius
// 0.45 m, centred at azimuth -90 deg, 60 deg apart), ids cam0..
std::vector<RayCamera> ArcCameras(int n = 3, double height_m = 0.6, double radius_m = 0.45,
                                  double center_deg = -90, double step_deg = 60);

// The sim's default region: 1.0 m x 0.8 m centred on the origin at 1 mm.
GroundGrid DefaultRegion(double resolution_m_per_px = 0.001);

// An upright spear, a spear leaning by `lean_rad` toward azimuth `azimuth_rad` with stem length
// `length_m`, a spear lying on the ground from `butt` along `azimuth_rad`, and a weed tuft of
// thin blades (seeded).
Stem UprightSpear(const Eigen::Vector2d& base, double height_m, double radius_m = 0.006);
Stem LeaningSpear(const Eigen::Vector2d& base, double length_m, double lean_rad, double azimuth_rad,
                  double radius_m = 0.006);
Stem LyingSpear(const Eigen::Vector2d& butt, double length_m, double azimuth_rad,
                double radius_m = 0.006);
std::vector<Stem> WeedTuft(const Eigen::Vector2d& base, uint64_t seed);

// The camera's tile over the whole region: 255 x the fraction of 2 x 2 sub-samples whose ray
// meets a stem.
GroundTile RenderTile(const RayCamera& camera, const std::vector<Stem>& stems,
                      const GroundGrid& region, TimeNs stamp_ns);
Instant RenderInstant(const std::vector<RayCamera>& cameras, const std::vector<Stem>& stems,
                      const GroundGrid& region, TimeNs stamp_ns);

}  // namespace asparagus::fusion::testing
