// libFuzzer target: a GigE Vision buffer as camera_node's capture receives it, then decoded and
// mapped as the camera pipeline does. Bytes 0-2: the camera's configured pixel format, width and
// height (small, so that whole frames fit an input); 3-7: the buffer's format, width and height as
// the stream reports them (signed 16-bit: Aravis's are ints); the rest: the buffer's pixels.
// FrameFromBuffer, CheckFrame, DecodeRgb, BinRgb and the shipped LEARNED map; a refusal (nullopt or
// std::invalid_argument) is the expected answer.
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "camera_node/learned_model.pb.h"
#include "camera_node/probability_map.h"
#include "common/config.h"
#include "common/frame_decode.h"
#include "fuzz/fuzz_support.h"

namespace {

using namespace asparagus;

config::PixelFormat Format(uint8_t byte) { return static_cast<config::PixelFormat>(byte % 4); }

void Receive(const config::Camera& camera, const StreamBuffer& buffer) {
  static const config::LearnedModel model =
      LoadConfig<config::LearnedModel>(ASPARAGUS_SOURCE_DIR "/camera_node/models/learned_field.pbtxt");
  // LEARNED maps are a pure function of the frame: one mapper serves every input.
  static camera::ProbabilityMapper mapper(config::LEARNED, config::MapOptions(), &model);
  std::string problem;
  const std::optional<Frame> frame = FrameFromBuffer(camera, buffer, &problem);
  if (!frame) return fuzz::Refused(problem.c_str());
  CheckFrame(*frame);
  DecodeRgb(*frame);
  BinRgb(*frame);
  cv::Mat map;
  mapper.Compute(*frame, map);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 8) return 0;
  config::Camera camera;
  camera.set_id("cam0");
  camera.set_pixel_format(Format(data[0]));
  camera.set_width_px(data[1] % 65);
  camera.set_height_px(data[2] % 65);
  int16_t width = 0, height = 0;
  std::memcpy(&width, data + 4, 2);
  std::memcpy(&height, data + 6, 2);
  const StreamBuffer buffer{Format(data[3]), width, height, data + 8, size - 8, 1'700'000'000'000'000'000, 1};
  try {
    Receive(camera, buffer);
  } catch (const std::invalid_argument& e) {
    fuzz::Refused(e);
  }
  return 0;
}
