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

// Every topic of the system as X(Id, PubSubType, name, QoS profile): the one list that ties a
// topic's name, type and profile together. Each becomes a descriptor struct below
// (topics::GroundTiles); common/topic_catalogue.h and the recorder walk the list. A new topic is a
// line here and its IDL file under idl/.
#define ASPARAGUS_TOPICS(X)                                                                                          \
  X(GroundTiles, asparagus_msgs::msg::GroundTilePubSubType, "rt/asparagus/ground_tiles", "ground_tiles")           \
  X(GroundImage, sensor_msgs::msg::ImagePubSubType, "rt/asparagus/ground_image", "ground_image")                    \
  X(Hypotheses, asparagus_msgs::msg::HypothesisArrayPubSubType, "rt/asparagus/hypotheses", "hypotheses")           \
  X(Tracks, asparagus_msgs::msg::TrackArrayPubSubType, "rt/asparagus/tracks", "tracks")                             \
  X(HarvestTargets, asparagus_msgs::msg::HarvestTargetPubSubType, "rt/asparagus/harvest_targets", "harvest_targets") \
  X(Calibration, asparagus_msgs::msg::RigCalibrationPubSubType, "rt/asparagus/calibration", "calibration")         \
  X(CalibFeatures, asparagus_msgs::msg::CalibFeaturesPubSubType, "rt/asparagus/calib_features", "calib_features")   \
  X(Odometry, geometry_msgs::msg::TwistWithCovarianceStampedPubSubType, "rt/asparagus/odometry", "odometry")       \
  X(Progress, asparagus_msgs::msg::ProgressPubSubType, "rt/asparagus/progress", "progress")                         \
  X(Triggers, asparagus_msgs::msg::TriggerPubSubType, "rt/asparagus/triggers", "triggers")                          \
  X(Diagnostics, diagnostic_msgs::msg::DiagnosticArrayPubSubType, "rt/diagnostics", "diagnostics")

#define ASPARAGUS_TOPIC(Id, Type, name, profile)     \
  struct Id {                                        \
    using PubSubType = Type;                         \
    static constexpr const char* kName = name;       \
    static constexpr const char* kProfile = profile; \
  };
ASPARAGUS_TOPICS(ASPARAGUS_TOPIC)
#undef ASPARAGUS_TOPIC

// tracker_node's readers of its step inputs: the same topics, with reader profiles that ask the
// writers for their history, so that a restarted tracker gets the instants it had not finished
// (deploy/README.md, "Crash survival"). Every other reader keeps the topic's profile.
struct GroundImageForTracker : GroundImage {
  static constexpr const char* kProfile = "ground_image_tracker";
};
struct HypothesesForTracker : Hypotheses {
  static constexpr const char* kProfile = "hypotheses_tracker";
};
struct OdometryForTracker : Odometry {
  static constexpr const char* kProfile = "odometry_tracker";
};
// The tiles in lockstep: camera_node's writer keeps its history (GroundTilesLockstep) for
// fusion_node's reader (GroundTilesForFusion), so that a restarted fusion gets the tiles of the
// instant it had not finished. In realtime both keep GroundTiles' profile, which the transport file
// defines: best effort over shared memory, reliable between computers (a tile spans ~130 datagrams
// there). The processes pick by pacing.
struct GroundTilesLockstep : GroundTiles {
  static constexpr const char* kProfile = "ground_tiles_lockstep";
};
struct GroundTilesForFusion : GroundTiles {
  static constexpr const char* kProfile = "ground_tiles_fusion";
};

}  // namespace asparagus::topics
