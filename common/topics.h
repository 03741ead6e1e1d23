// The topics of the system: name, type and QoS profile (deploy/dds/qos.xml) in one place.
// idl/README.md documents rate, publisher and subscribers of each.
#pragma once

#include "asparagus_msgs/msg/CalibFeaturesPubSubTypes.h"
#include "asparagus_msgs/msg/GroundTilePubSubTypes.h"
#include "asparagus_msgs/msg/HarvestTargetPubSubTypes.h"
#include "asparagus_msgs/msg/HypothesisArrayPubSubTypes.h"
#include "asparagus_msgs/msg/ProgressPubSubTypes.h"
#include "asparagus_msgs/msg/RigCalibrationPubSubTypes.h"
#include "asparagus_msgs/msg/TrackArrayPubSubTypes.h"
#include "asparagus_msgs/msg/TriggerPubSubTypes.h"
#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "geometry_msgs/msg/TwistWithCovarianceStampedPubSubTypes.h"
#include "sensor_msgs/msg/ImagePubSubTypes.h"

namespace asparagus::topics {

#define ASPARAGUS_TOPIC(Id, Type, name, profile) \
  struct Id {                                    \
    using PubSubType = Type;                     \
    static constexpr const char* kName = name;   \
    static constexpr const char* kProfile = profile; \
  }

ASPARAGUS_TOPIC(GroundTiles, asparagus_msgs::msg::GroundTilePubSubType, "rt/asparagus/ground_tiles", "ground_tiles");
ASPARAGUS_TOPIC(GroundImage, sensor_msgs::msg::ImagePubSubType, "rt/asparagus/ground_image", "ground_image");
ASPARAGUS_TOPIC(Hypotheses, asparagus_msgs::msg::HypothesisArrayPubSubType, "rt/asparagus/hypotheses", "hypotheses");
ASPARAGUS_TOPIC(Tracks, asparagus_msgs::msg::TrackArrayPubSubType, "rt/asparagus/tracks", "tracks");
ASPARAGUS_TOPIC(HarvestTargets, asparagus_msgs::msg::HarvestTargetPubSubType, "rt/asparagus/harvest_targets", "harvest_targets");
ASPARAGUS_TOPIC(Calibration, asparagus_msgs::msg::RigCalibrationPubSubType, "rt/asparagus/calibration", "calibration");
ASPARAGUS_TOPIC(CalibFeatures, asparagus_msgs::msg::CalibFeaturesPubSubType, "rt/asparagus/calib_features", "calib_features");
ASPARAGUS_TOPIC(Odometry, geometry_msgs::msg::TwistWithCovarianceStampedPubSubType, "rt/asparagus/odometry", "odometry");
ASPARAGUS_TOPIC(Progress, asparagus_msgs::msg::ProgressPubSubType, "rt/asparagus/progress", "progress");
ASPARAGUS_TOPIC(Triggers, asparagus_msgs::msg::TriggerPubSubType, "rt/asparagus/triggers", "triggers");
ASPARAGUS_TOPIC(Diagnostics, diagnostic_msgs::msg::DiagnosticArrayPubSubType, "rt/diagnostics", "diagnostics");

#undef ASPARAGUS_TOPIC

}  // namespace asparagus::topics
