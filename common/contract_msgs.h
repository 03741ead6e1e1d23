// The one converter of each contract to and from its DDS message (idl/README.md): the node
// executables and tools convert with these, the libraries never see a message.
#pragma once

#include <optional>

#include "asparagus_msgs/msg/GroundTile.h"
#include "asparagus_msgs/msg/HarvestTarget.h"
#include "asparagus_msgs/msg/HypothesisArray.h"
#include "asparagus_msgs/msg/RigCalibration.h"
#include "asparagus_msgs/msg/TrackArray.h"
#include "common/ground_image.h"
#include "common/ground_tile.h"
#include "common/harvest_target.h"
#include "common/hypothesis.h"
#include "common/odometry.h"
#include "common/rig_calibration.h"
#include "common/track.h"
#include "geometry_msgs/msg/TwistWithCovarianceStamped.h"
#include "sensor_msgs/msg/Image.h"

namespace asparagus {

asparagus_msgs::msg::GroundTile ToMsg(const GroundTile& tile);
// The same into *msg, reusing its buffers: the frame path's (no allocation once they are sized).
void ToMsg(const GroundTile& tile, asparagus_msgs::msg::GroundTile* msg);
// The tile's bytes are copied. Data whose length is not the region's comes out as a 1 x length
// image, which a reader's checks then refuse (fusion's TileSynchroniser: wrong size).
GroundTile FromMsg(const asparagus_msgs::msg::GroundTile& msg);

asparagus_msgs::msg::HypothesisArray ToMsg(const HypothesisArray& hypotheses);
HypothesisArray FromMsg(const asparagus_msgs::msg::HypothesisArray& msg);

asparagus_msgs::msg::HarvestTarget ToMsg(const HarvestTarget& target);
HarvestTarget FromMsg(const asparagus_msgs::msg::HarvestTarget& msg);

asparagus_msgs::msg::TrackArray ToMsg(const TrackArray& tracks);
TrackArray FromMsg(const asparagus_msgs::msg::TrackArray& msg);

// The twist's linear x and y, its angular z and their covariance (row-major 6x6 over x, y, z and
// the rotations about x, y, z). What a rig on the ground does not measure (linear z, the rates
// about x and y) goes out as 0 with variance 1e6 and is not read.
geometry_msgs::msg::TwistWithCovarianceStamped ToMsg(const Odometry& odometry);
Odometry FromMsg(const geometry_msgs::msg::TwistWithCovarianceStamped& msg);

// The image as mono8, one byte per pixel, rows unpadded, into *msg, reusing its buffer: the frame
// path's (no allocation once it is sized). The grid is not sent. Throws std::invalid_argument for
// an image that is not CV_8UC1.
void ToMsg(const GroundImage& image, sensor_msgs::msg::Image* msg);
// The image on `region` (the reader's rig config's ground region), its pixels copied; nullopt when
// it cannot be that: an encoding other than mono8, a width or height other than the region's,
// padded rows (step other than width), or data of another length than step x height.
std::optional<GroundImage> FromMsg(const sensor_msgs::msg::Image& msg, const GroundGrid& region);

asparagus_msgs::msg::RigCalibration ToMsg(const RigCalibration& calibration);
// Every camera of the message (an id the message repeats comes out twice, and Find gives the
// first). Throws std::invalid_argument naming the camera for a focal length that is not finite
// and > 0, a principal point or distortion coefficient that is not finite, or a width or height
// of 0: the calibration as a whole is malformed.
RigCalibration FromMsg(const asparagus_msgs::msg::RigCalibration& msg);

}  // namespace asparagus
