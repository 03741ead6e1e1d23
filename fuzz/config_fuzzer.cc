// libFuzzer target: configuration text as the nodes load it. The first line names the schema
// (rig, camera_node, fusion_node, tracker_node, calib_node, supervisor, learned_model), the rest
// is the file: ParseConfig with the schema's rules, then what a node does next with a valid one
// (the rig's cross-field checks and its geometry; a learned model's checks and one map with it).
// A ConfigError or std::invalid_argument is the expected answer to bad text; anything else is a bug.
#include <opencv2/core.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

#include "calib_node/calib_node_config.pb.h"
#include "camera_node/camera_node_config.pb.h"
#include "camera_node/learned_model.pb.h"
#include "camera_node/probability_map.h"
#include "common/config.h"
#include "common/rig.h"
#include "deploy/supervisor/supervisor_config.pb.h"
#include "fuzz/fuzz_support.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace {

using namespace asparagus;

void UseRig(const config::Rig& rig) {
  for (const config::Camera& camera : rig.camera()) {
    ToCameraModel(camera);
    ToPose(camera.t_rig_cam());
  }
  ToTileGrid(rig.ground_region());
}

void UseLearnedModel(const config::LearnedModel& model) {
  camera::CheckLearnedModel(model);
  camera::ProbabilityMapper mapper(config::LEARNED, config::MapOptions(), &model);
  Frame frame;
  frame.camera_id = "fuzz";
  frame.pixel_format = config::RGB8;
  frame.raw = cv::Mat(8, 8, CV_8UC3, cv::Scalar(40, 120, 30));
  cv::Mat map;
  mapper.Compute(frame, map);
}

template <class T>
T Parse(std::string_view text) {
  return ParseConfig<T>(text, "fuzz.pbtxt");
}

void ParseKind(std::string_view kind, std::string_view text) {
  if (kind == "rig") UseRig(ParseConfig<config::Rig>(text, "rig.pbtxt", &CheckRig));
  else if (kind == "camera_node") Parse<config::CameraNodeConfig>(text);
  else if (kind == "fusion_node") Parse<config::FusionNodeConfig>(text);
  else if (kind == "tracker_node") Parse<config::TrackerNodeConfig>(text);
  else if (kind == "calib_node") Parse<config::CalibNodeConfig>(text);
  else if (kind == "supervisor") Parse<config::SupervisorConfig>(text);
  else if (kind == "learned_model") UseLearnedModel(Parse<config::LearnedModel>(text));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t eol = input.find('\n');
  if (eol == std::string_view::npos) return 0;
  try {
    ParseKind(input.substr(0, eol), input.substr(eol + 1));
  } catch (const ConfigError& e) {
    fuzz::Refused(e);
  } catch (const std::invalid_argument& e) {
    fuzz::Refused(e);
  }
  return 0;
}
