// libFuzzer target: a camera's frame recording as camera_node reads it (its `recording` source).
// Bytes that start with MCAP's magic are the whole file, replayed by RecordingReplay (summary or
// recovered summary, the camera's channel, every frame decoded and checked against the camera);
// any other bytes are one recorded message, through DecodeRecordedFrame. Every frame that comes
// out is decoded and mapped as the camera pipeline does. The camera is seed_writer's: cam0,
// 16 x 12 BayerRG8. A refusal (state kFailed, std::invalid_argument) is the expected answer.
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "camera_node/capture/frame_recording.h"
#include "camera_node/learned_model.pb.h"
#include "camera_node/probability_map.h"
#include "common/config.h"
#include "common/frame_decode.h"
#include "fuzz/fuzz_support.h"
#include "recording/mcap.h"
#include "recording/mcap_records.h"

namespace {

using namespace asparagus;

config::Camera Camera() {
  config::Camera camera;
  camera.set_id("cam0");
  camera.set_pixel_format(config::BAYER_RG8);
  camera.set_width_px(16);
  camera.set_height_px(12);
  return camera;
}

void Map(const Frame& frame) {
  static const config::LearnedModel model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_field.pbtxt");
  static camera::ProbabilityMapper mapper(config::LEARNED, config::MapOptions(), &model);
  CheckFrame(frame);
  DecodeRgb(frame);
  cv::Mat map;
  mapper.Compute(frame, map);
}

void Replay(const config::Camera& camera, const uint8_t* data, size_t size) {
  camera::RecordingReplay replay(camera, "fuzz.mcap", std::make_unique<recording::mcap::MemorySource>(data, size),
                                 /*realtime=*/false, /*lockstep=*/false);
  while (const std::optional<Frame> frame = replay.Next(0)) Map(*frame);
  const camera::CaptureStatus status = replay.Status();
  if (!status.last_error.empty()) fuzz::Refused(status.last_error.c_str());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const config::Camera camera = Camera();
  using recording::mcap::detail::kMagic;  // the format's 8 bytes
  if (size >= sizeof kMagic && std::memcmp(data, kMagic, sizeof kMagic) == 0) {
    Replay(camera, data, size);
    return 0;
  }
  try {
    Map(camera::DecodeRecordedFrame(camera, data, size));
  } catch (const std::invalid_argument& e) {
    fuzz::Refused(e);
  }
  return 0;
}
