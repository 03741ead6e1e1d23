// The harvest target, one of the system's contracts and its output (rt/asparagus/harvest_targets,
// HarvestTarget.idl): tracker_node makes it, the cutter's controller and the monitors read it;
// common/contract_msgs.h converts it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "common/time.h"

namespace asparagus {

// Values of HarvestTarget_Constants (0: not decided yet).
enum class Decision : uint8_t { kNone = 0, kHarvest = 1, kDiscard = 2, kLeave = 3 };

// One decision about one spear, published once.
struct HarvestTarget {
  TimeNs trigger_stamp_ns = 0;  // the instant of the step that decided
  uint64_t track_id = 0;
  Decision decision = Decision::kNone;
  // The cut point (the base raised by the cut height), rig and field frames, metres.
  Eigen::Vector3d cut_point_rig = Eigen::Vector3d::Zero();
  Eigen::Vector3d cut_point_field = Eigen::Vector3d::Zero();
  // The stem's length, metres, and its sigma.
  double stem_length_m = 0;
  double stem_length_sigma_m = 0;
  // Covariance of the base (x, y), rig axes, m^2.
  Eigen::Matrix2d base_covariance_m2 = Eigen::Matrix2d::Zero();
  // When the cutter reaches the cut point at the current speed; none when the rig is not moving
  // toward the cutter.
  std::optional<TimeNs> expected_at_cutter_ns;
  // The length was still uncertain when the spear left the view (decided on the best estimate).
  bool uncertain = false;
  // False for a cut that comes less than one cutter cycle after another: one cutter cannot do
  // both. Always true for kLeave.
  bool reachable = true;
};

}  // namespace asparagus
