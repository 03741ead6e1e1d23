// The rig configuration (common/config/rig.proto): loading with its cross-field checks, and
// conversion to the geometry types.
#pragma once

#include <string>

#include "common/config/rig.pb.h"
#include "common/geometry.h"

namespace asparagus {

class ConfigProblems;

// Cross-field rules of a rig: unique camera ids, a source per camera, unit quaternions, a principal
// point inside the image, ordered region and harvest-window bounds.
void CheckRig(const config::Rig& rig, ConfigProblems& problems);
// Loads and checks a rig file; throws ConfigError.
config::Rig LoadRig(const std::string& path);

CameraModel ToCameraModel(const config::Camera& camera);
Pose3 ToPose(const config::Pose& pose);
config::Pose ToConfigPose(const Pose3& pose);
GroundGrid ToGroundGrid(const config::GroundRegion& region);
// The grid the cameras' ground tiles lie on: the region's, grown by its tile margin on every side.
GroundGrid ToTileGrid(const config::GroundRegion& region);

// The rig config a field deployment starts from: each camera's pose displaced by `rotation_deg`
// and `translation_m` in random directions (the same for a seed), with the in-ground mean of the
// displacements removed (the rig origin is defined by the camera cluster as the drawing places
// it). For tests and the online calibration's end-to-end checks.
config::Rig PerturbedRig(const config::Rig& truth, double rotation_deg, double translation_m, uint32_t seed);

}  // namespace asparagus
