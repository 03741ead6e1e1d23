// Helpers of the GigE tests: seeded frames, a content checksum, an Aravis client.
#pragma once

#include <arv.h>
#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/gige_stream.h"
#include "sim/gige/frame_provider.h"

namespace asparagus::sim::gige::testing {

inline uint64_t Fnv1a(const void* data, size_t size) {
  uint64_t h = 1469598103934665603ull;
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}
inline uint64_t Fnv1a(const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  return Fnv1a(c.data, c.total() * c.elemSize());
}

// `triggers` frames per camera of random content (seeded by camera and trigger).
inline std::shared_ptr<InMemoryFrames> RandomFrames(int cameras, int triggers, int width,
                                                    int height, int type, TimeNs period_ns,
                                                    TimeNs first_stamp_ns = 1'000'000'000) {
  std::vector<TimeNs> stamps;
  for (int t = 0; t < triggers; ++t) stamps.push_back(first_stamp_ns + t * period_ns);
  auto frames = std::make_shared<InMemoryFrames>(cameras, stamps);
  for (int c = 0; c < cameras; ++c) {
    for (int t = 0; t < triggers; ++t) {
      cv::Mat m(height, width, type);
      cv::RNG rng(1000 * c + t + 1);
      rng.fill(m, cv::RNG::UNIFORM, 0, 256);
      frames->Set(c, t, m);
    }
  }
  return frames;
}

// A received buffer, copied.
struct Received {
  ArvBufferStatus status;
  TimeNs stamp_ns;
  uint64_t frame_id;
  ArvPixelFormat format;
  int width, height;
  std::vector<uint8_t> data;
};

// Captures up to `count` buffers from an opened camera, stopping at `deadline_s`.
inline std::vector<Received> Capture(ArvCamera* camera, int count, double deadline_s) {
  std::vector<Received> out;
  GError* error = nullptr;
  size_t payload = 0;
  ArvStream* stream = OpenGigeStream(camera, 8, &error, &payload);
  if (stream == nullptr) {
    g_clear_error(&error);
    return out;
  }
  arv_camera_start_acquisition(camera, nullptr);
  const gint64 end_us = g_get_monotonic_time() + static_cast<gint64>(deadline_s * 1e6);
  while (static_cast<int>(out.size()) < count && g_get_monotonic_time() < end_us) {
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, 100000);
    if (b == nullptr) continue;
    size_t size = 0;
    const auto* d = static_cast<const uint8_t*>(arv_buffer_get_data(b, &size));
    // The in-process fake stream fills the buffer without setting its received size.
    if (size == 0) size = payload;
    out.push_back({arv_buffer_get_status(b), static_cast<TimeNs>(arv_buffer_get_timestamp(b)),
                   arv_buffer_get_frame_id(b), arv_buffer_get_image_pixel_format(b),
                   arv_buffer_get_image_width(b), arv_buffer_get_image_height(b),
                   std::vector<uint8_t>(d, d + size)});
    arv_stream_push_buffer(stream, b);
  }
  arv_camera_stop_acquisition(camera, nullptr);
  g_object_unref(stream);
  return out;
}

}  // namespace asparagus::sim::gige::testing
