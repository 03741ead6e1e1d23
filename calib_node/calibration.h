// A rig calibration (every camera's T_rig_cam, the ground plane, quality figures), its text
// persistence, and the result type of calibration steps.
//
// Frames: the rig frame has z = 0 on the ground (z up, orthogonal to it), x along travel, origin
// on the ground below the rig; T_rig_cam maps camera-frame (OpenCV) points into the rig frame.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/config/rig.pb.h"
#include "common/geometry.h"
#include "common/rig_calibration.h"
#include "common/time.h"

namespace asparagus::calib {

// A value or the reason there is none (expected failures: too few points, residual too high...).
template <class T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit on purpose
  static Result Failure(std::string reason) { return Result(std::move(reason), 0); }
  bool ok() const { return value_.has_value(); }
  const T& value() const { return *value_; }
  T& value() { return *value_; }
  const std::string& reason() const { return reason_; }

 private:
  Result(std::string reason, int) : reason_(std::move(reason)) {}
  std::optional<T> value_;
  std::string reason_;
};

struct CameraPose {
  std::string camera_id;
  Pose3 T_rig_cam = Pose3::Identity();
  double reprojection_rms_px = 0;  // this camera's observations in the solve
  int observations = 0;
};

// z = a x + b y + c (x, y, z in metres, rig frame).
struct GroundPlane {
  double a = 0, b = 0, c = 0;
};

struct Quality {
  double reprojection_rms_px = 0;
  double plane_residual_mm = 0;  // RMS distance of the ground inliers to the plane
  int points_used = 0;           // triangulated points kept by the bundle adjustment
  int ground_points = 0;         // of which ground-plane inliers
};

struct Calibration {
  uint32_t version = 0;  // 0: the nominal calibration of the rig config
  TimeNs stamp_ns = 0;   // the last trigger instant whose features went into it
  std::vector<CameraPose> cameras;
  GroundPlane ground_plane;
  Quality quality;

  // The camera of this id, or nullptr.
  const CameraPose* Find(const std::string& camera_id) const;
};

// Version 0: the rig config's nominal poses, ground z = 0, no quality figures.
Calibration NominalCalibration(const config::Rig& rig);

// The contract calib_node publishes: every rig camera, in the rig's order, with the intrinsics of
// the rig config (calib_node calibrates extrinsics only) and `c`'s pose; `apply_from_ns`: the first
// trigger instant it applies to. Throws std::invalid_argument when `c` has no pose for a rig camera.
RigCalibration ToRigCalibration(const Calibration& c, const config::Rig& rig, TimeNs apply_from_ns);

// Text format (calib_node/calibration.proto, message asparagus.calib.Calibration).
std::string SaveCalibration(const Calibration& calibration);
// Parses and checks text written by SaveCalibration against the rig: every rig camera present
// once, no unknown camera, unit quaternions. `source` names the text in the reason (a file).
Result<Calibration> LoadCalibration(const std::string& text, const std::string& source,
                                    const config::Rig& rig);

// The mean of calibrations of one rig in one rig frame (same cameras in the same order; at least
// one): per camera the mean translation and the normalised sign-aligned quaternion mean; the
// ground plane from the mean unit normal and the mean height along it. Version, stamp and quality
// are the last one's.
Calibration MeanCalibration(const std::vector<Calibration>& pool);

// Position difference (metres) and rotation angle (radians) between two poses.
std::pair<double, double> PoseDifference(const Pose3& a, const Pose3& b);

}  // namespace asparagus::calib
