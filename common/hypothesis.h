// The spear hypothesis, one of the system's contracts (rt/asparagus/hypotheses,
// HypothesisArray.idl): an upright or leaning spear's base found in one instant's tiles. fusion_node
// makes them, tracker_node tracks them; common/contract_msgs.h converts them.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus {

struct Hypothesis {
  // The spear's base on the ground, rig frame (z = 0), metres, and its covariance, rig axes, m^2.
  Eigen::Vector2d base_rig = Eigen::Vector2d::Zero();
  Eigen::Matrix2d base_covariance_m2 = Eigen::Matrix2d::Identity() * 1e-6;
  // The stem's length from the ground to the apex (what the harvest rule measures), metres, and its
  // variance, m^2.
  double stem_length_m = 0;
  double stem_length_variance_m2 = 1e-5;
  // Every arm was cut off by its camera's edge of sight: stem_length_m bounds it from below only.
  bool stem_length_is_lower_bound = false;
  // The arms' mean blob score (paper eq. 2; lower is more spear-like).
  double score = 0;
  // The cameras whose arms form it.
  std::vector<std::string> camera_ids;
};

// The hypotheses of one trigger instant.
struct HypothesisArray {
  TimeNs trigger_stamp_ns = 0;
  // The newest calibration version of the tiles fused.
  uint32_t calibration_version = 0;
  // The cameras whose tiles were fused (fewer than the rig has: degraded).
  std::vector<std::string> camera_ids;
  std::vector<Hypothesis> hypotheses;
  // fusion_node sent this instant's fused ground image before the hypotheses.
  bool ground_image_published = false;
};

}  // namespace asparagus
