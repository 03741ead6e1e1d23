#include "common/frame_decode.h"

#include <opencv2/imgproc.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace asparagus {
namespace {

std::string Describe(const Frame& f) {
  return "camera '" + f.camera_id + "' frame " + std::to_string(f.frame_index) + ": ";
}

}  // namespace

std::optional<Frame> FrameFromBuffer(const config::Camera& camera, const StreamBuffer& b, std::string* problem) {
  const int type = b.pixel_format == config::RGB8 ? CV_8UC3 : CV_8UC1;
  if (b.pixel_format != camera.pixel_format() || b.width_px != static_cast<int64_t>(camera.width_px()) ||
      b.height_px != static_cast<int64_t>(camera.height_px()) || b.data == nullptr ||
      b.size < static_cast<size_t>(b.width_px) * static_cast<size_t>(b.height_px) * CV_ELEM_SIZE(type)) {
    *problem = "camera " + camera.id() + ": frame " + std::to_string(b.width_px) + "x" + std::to_string(b.height_px) +
               " of " + std::to_string(b.size) + " bytes does not match the configured size and pixel format";
    return std::nullopt;
  }
  Frame frame;
  frame.camera_id = camera.id();
  frame.trigger_stamp_ns = b.timestamp_ns;
  frame.frame_index = b.frame_id;
  frame.pixel_format = b.pixel_format;
  frame.raw = cv::Mat(b.height_px, b.width_px, type, const_cast<void*>(b.data)).clone();
  return frame;
}

void CheckFrame(const Frame& f) {
  int expected_type = -1;
  switch (f.pixel_format) {
    case config::BAYER_RG8:
    case config::MONO8:
      expected_type = CV_8UC1;
      break;
    case config::RGB8:
      expected_type = CV_8UC3;
      break;
    default:
      throw std::invalid_argument(Describe(f) + "unsupported pixel format " +
                                  std::to_string(static_cast<int>(f.pixel_format)));
  }
  if (f.raw.empty()) throw std::invalid_argument(Describe(f) + "no pixels");
  if (f.raw.type() != expected_type)
    throw std::invalid_argument(Describe(f) + "pixel buffer of OpenCV type " +
                                std::to_string(f.raw.type()) + " does not match pixel format " +
                                config::PixelFormat_Name(f.pixel_format));
  if (f.raw.cols % 2 != 0 || f.raw.rows % 2 != 0)
    throw std::invalid_argument(Describe(f) + "odd image size " + std::to_string(f.raw.cols) +
                                "x" + std::to_string(f.raw.rows) + " (2x2 cells needed)");
}

cv::Mat DecodeRgb(const Frame& f) {
  CheckFrame(f);
  cv::Mat rgb;
  switch (f.pixel_format) {
    case config::BAYER_RG8:
      // OpenCV names Bayer patterns by the second row's second and third pixels: an RGGB mosaic
      // is its "BG" pattern.
      cv::cvtColor(f.raw, rgb, cv::COLOR_BayerBG2RGB);
      break;
    case config::MONO8:
      cv::cvtColor(f.raw, rgb, cv::COLOR_GRAY2RGB);
      break;
    default:
      rgb = f.raw.clone();
  }
  return rgb;
}

__attribute__((target_clones("avx2", "default"))) void BinRow(const Frame& f, int y, uint8_t* r,
                                                               uint8_t* g, uint8_t* b) {
  const int n = f.raw.cols / 2;
  const uint8_t* s0 = f.raw.ptr<uint8_t>(2 * y);
  const uint8_t* s1 = f.raw.ptr<uint8_t>(2 * y + 1);
  switch (f.pixel_format) {
    case config::BAYER_RG8:
      for (int x = 0; x < n; ++x) {
        r[x] = s0[2 * x];
        g[x] = static_cast<uint8_t>((s0[2 * x + 1] + s1[2 * x] + 1) >> 1);
        b[x] = s1[2 * x + 1];
      }
      break;
    case config::MONO8:
      for (int x = 0; x < n; ++x) {
        const auto v =
            static_cast<uint8_t>((s0[2 * x] + s0[2 * x + 1] + s1[2 * x] + s1[2 * x + 1] + 2) >> 2);
        r[x] = g[x] = b[x] = v;
      }
      break;
    default:
      for (int x = 0; x < n; ++x) {
        const uint8_t* a = s0 + 6 * x;
        const uint8_t* c = s1 + 6 * x;
        r[x] = static_cast<uint8_t>((a[0] + a[3] + c[0] + c[3] + 2) >> 2);
        g[x] = static_cast<uint8_t>((a[1] + a[4] + c[1] + c[4] + 2) >> 2);
        b[x] = static_cast<uint8_t>((a[2] + a[5] + c[2] + c[5] + 2) >> 2);
      }
  }
}

cv::Mat BinRgb(const Frame& f) {
  CheckFrame(f);
  const int w = f.raw.cols / 2, h = f.raw.rows / 2;
  cv::Mat out(h, w, CV_8UC3);
  std::vector<uint8_t> r(w), g(w), b(w);
  for (int y = 0; y < h; ++y) {
    BinRow(f, y, r.data(), g.data(), b.data());
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      o[3 * x] = r[x];
      o[3 * x + 1] = g[x];
      o[3 * x + 2] = b[x];
    }
  }
  return out;
}

}  // namespace asparagus
