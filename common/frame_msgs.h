// A camera's raw frame (common/frame.h) as the message asparagus_msgs/CameraFrame that
// camera_node's frame recordings hold, and as its CDR bytes (the MCAP `cdr` encoding: a 4-byte
// encapsulation header, then XCDR1 data, as Fast DDS serializes it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "asparagus_msgs/msg/CameraFrame.h"
#include "common/frame.h"

namespace asparagus {

// The IDL type name of the message (its MCAP schema name) and its name on the wire.
constexpr const char* kCameraFrameIdlType = "asparagus_msgs::msg::CameraFrame";
constexpr const char* kCameraFrameDdsType = "asparagus_msgs::msg::dds_::CameraFrame_";

// sensor_msgs/Image's encoding of a pixel format ("bayer_rggb8", "mono8", "rgb8"), and back
// (nullopt for any other name).
const char* ImageEncoding(config::PixelFormat format);
std::optional<config::PixelFormat> PixelFormatOfEncoding(const std::string& encoding);

// The frame's pixels are copied. Throws std::invalid_argument for a frame CheckFrame refuses.
void ToMsg(const Frame& frame, asparagus_msgs::msg::CameraFrame* msg);
// Throws std::invalid_argument naming what is wrong: an unknown encoding, a step or data length
// that do not match width, height and encoding.
Frame FromMsg(const asparagus_msgs::msg::CameraFrame& msg);

// The CDR bytes of the frame's message into *bytes (resized; its capacity is reused).
void SerializeFrame(const Frame& frame, std::vector<uint8_t>* bytes);
// The frame of CDR bytes; throws std::invalid_argument for bytes that are not a CameraFrame
// (cut short, a length beyond the data, an unknown encapsulation) or that FromMsg refuses.
Frame DeserializeFrame(const uint8_t* data, size_t size);

}  // namespace asparagus
