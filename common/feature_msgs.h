// The sparse features of common/features.h as the DDS message rt/asparagus/calib_features carries.
#pragma once

#include "asparagus_msgs/msg/CalibFeatures.h"
#include "common/features.h"

namespace asparagus {

asparagus_msgs::msg::CalibFeatures ToMsg(const CameraFeatures& features);
// The message's features; it must have passed the reader's checks (descriptor length, keypoints).
CameraFeatures FromMsg(const asparagus_msgs::msg::CalibFeatures& message);

}  // namespace asparagus
