// Decoding of raw camera pixels (Frame::raw) into colour images.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "common/frame.h"

namespace asparagus {

// One image buffer as a GigE Vision stream delivered it (Aravis's accessors, no Aravis types).
struct StreamBuffer {
  config::PixelFormat pixel_format = config::PIXEL_FORMAT_UNSPECIFIED;  // unspecified: not one we know
  int width_px = 0;
  int height_px = 0;
  const void* data = nullptr;
  size_t size = 0;  // bytes at data
  TimeNs timestamp_ns = 0;
  uint64_t frame_id = 0;
};

// The frame of a buffer of `camera` (its pixels copied), or nullopt with *problem naming the camera
// when the buffer's format or size is not the configured one or it holds too few bytes for them.
std::optional<Frame> FrameFromBuffer(const config::Camera& camera, const StreamBuffer& buffer, std::string* problem);

// Checks that `frame.raw` matches `frame.pixel_format` (type, non-empty, even size for the Bayer
// mosaic and for binning); throws std::invalid_argument naming the camera and the problem.
void CheckFrame(const Frame& frame);

// Full-resolution RGB (CV_8UC3, R, G, B order). BAYER_RG8 (RGGB: R at (0, 0)) is demosaiced
// bilinearly by OpenCV; MONO8 gives R = G = B. Throws like CheckFrame.
cv::Mat DecodeRgb(const Frame& frame);

// One row of the 2x2-binned image: pixel x of binned row y averages full-resolution pixels
// (2x..2x+1, 2y..2y+1); for the RGGB mosaic that is R, the mean of both G, and B of one cell,
// so no demosaicing is needed. The binned pixel's centre is at full-resolution pixel
// (2x + 0.5, 2y + 0.5). `r`, `g`, `b` hold frame.raw.cols / 2 values each. No checks (hot path;
// call CheckFrame once per frame).
void BinRow(const Frame& frame, int y, uint8_t* r, uint8_t* g, uint8_t* b);

// The whole binned image as RGB (CV_8UC3, raw.cols / 2 x raw.rows / 2). Throws like CheckFrame.
cv::Mat BinRgb(const Frame& frame);

}  // namespace asparagus
