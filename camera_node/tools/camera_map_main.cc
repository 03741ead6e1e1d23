// camera_map: the probability map of any image file (PNG, JPEG, ...), with any method, so maps
// can be tried on photos from a real field. Usage: kUsage below (camera_map --help).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <exception>
#include <optional>
#include <string>

#include "camera_node/camera_node_config.pb.h"
#include "camera_node/probability_map.h"
#include "camera_node/tools/image_input.h"
#include "common/command_line.h"
#include "common/config.h"

namespace {

using namespace asparagus;

const std::string kShippedConfig = ASPARAGUS_SOURCE_DIR "/deploy/config/camera_node.pbtxt";

constexpr const char* kUsage = R"(usage: camera_map <image> -o out.png [options]

Writes the spear-probability map of an image (8-bit: 0 = no spear, 255 = spear; camera_node/README.md).
  -o FILE             the map (any extension OpenCV writes: .png, .tif, .bmp, .jpg, ...)
  --method M          PAPER_PCA, GREEN_PCA, CHROMA or LEARNED (default: the method and model of
                      the shipped field config, deploy/config/camera_node.pbtxt)
  --model FILE        the LEARNED model (default: the shipped config's classifier_file)
  --config FILE       take method, model and map options from this camera_node config instead
  --encoding E        linear or srgb: how the image encodes light. Default: what its camera
                      delivered: a frame of a simulator dataset takes its rig camera's encoding
                      (linear unless the rig says SRGB); any other image is taken as a photo, srgb.
                      Machine-vision cameras deliver linear unless set to gamma.
  --chroma P          CHROMA's projection: NEG_CB_CR (default) or EXCESS_GREEN
  --no-bin            map at the image's resolution (default: binned 2x2, as the camera node)
  --threshold         write the map thresholded at the method's working threshold (0 / 255)
  --help              this text
16-bit images are scaled to 8 bits from their largest value's bit depth (said on stderr);
grayscale images, truncated files and images under 2x2 pixels are refused (exit 1).
Exit codes: 0 done, 1 bad input or output, 2 bad option.
)";

struct Options {
  std::string input, output, method, model, config = kShippedConfig, chroma;
  std::optional<config::ColourEncoding> encoding;
  bool bin = true, threshold = false;
};

// The method, options and model: the config's, then what the command line changes.
struct Map {
  config::MapMethod method = config::MAP_METHOD_UNSPECIFIED;
  config::MapOptions options;
  std::optional<config::LearnedModel> model;
};

Map ChooseMap(const Options& o) {
  Map m;
  std::string model_path = o.model;
  if (o.method.empty() || (o.method == "LEARNED" && model_path.empty())) {
    const auto node = LoadConfig<config::CameraNodeConfig>(o.config);
    m.method = node.map_method();
    m.options = node.map_options();
    if (model_path.empty() && node.has_classifier_file()) model_path = ResolveConfigPath(o.config, node.classifier_file());
  }
  if (!o.method.empty() && !config::MapMethod_Parse(o.method, &m.method))
    throw std::invalid_argument("unknown method '" + o.method + "'");
  if (!o.chroma.empty()) {
    config::ChromaProjection projection;
    if (!config::ChromaProjection_Parse(o.chroma, &projection))
      throw std::invalid_argument("unknown chroma projection '" + o.chroma + "'");
    m.options.set_chroma_projection(projection);
  }
  if (m.method == config::LEARNED) {
    if (model_path.empty()) throw std::invalid_argument("--method LEARNED needs --model");
    m.model = LoadConfig<config::LearnedModel>(model_path);
  }
  return m;
}

int Run(const Options& o) {
  Map m;
  try {
    m = ChooseMap(o);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "camera_map: %s (see camera_map --help)\n", e.what());
    return 2;
  }
  std::string ext = o.output.substr(o.output.find_last_of('.') == std::string::npos ? o.output.size()
                                                                                     : o.output.find_last_of('.'));
  if (!cv::haveImageWriter(o.output)) {
    std::fprintf(stderr, "camera_map: cannot write '%s': OpenCV has no writer for the extension '%s' (use .png)\n",
                 o.output.c_str(), ext.c_str());
    return 1;
  }
  camera::ImageInput in = camera::ReadImageInput(o.input, o.encoding);
  for (const auto& note : in.notes) std::fprintf(stderr, "camera_map: %s\n", note.c_str());
  m.options.set_input_encoding(in.encoding);
  camera::ProbabilityMapper mapper(m.method, m.options, m.model ? &*m.model : nullptr);
  cv::Mat map;
  if (o.bin) {
    mapper.Compute(in.frame, map);
  } else {
    if (in.frame.pixel_format != config::RGB8) throw std::runtime_error(o.input + ": --no-bin needs a colour image");
    mapper.ComputeRgb(in.frame.raw, map);
  }
  if (o.threshold) cv::threshold(map, map, mapper.working_threshold() - 1, 255, cv::THRESH_BINARY);
  if (!cv::imwrite(o.output, map)) {
    std::fprintf(stderr, "camera_map: cannot write '%s'\n", o.output.c_str());
    return 1;
  }
  std::printf("%s: %dx%d map, method %s, working threshold %d\n", o.output.c_str(), map.cols, map.rows,
              config::MapMethod_Name(m.method).c_str(), mapper.working_threshold());
  return 0;
}

const CommandSpec kSpec{{"-o", "--method", "--model", "--config", "--chroma", "--encoding"}, {"--no-bin", "--threshold"},
                        /*positional=*/true};

Options ParseArgs(const CommandLine& c) {
  Options o;
  if (c.positional().size() > 1) throw UsageError("more than one input image");
  if (c.positional().empty() || !c.Has("-o")) throw UsageError("an input image and -o are required");
  o.input = c.positional()[0];
  o.output = c.Text("-o");
  o.method = c.Text("--method");
  o.model = c.Text("--model");
  o.config = c.Text("--config", kShippedConfig);
  o.chroma = c.Text("--chroma");
  if (c.Has("--encoding")) {
    const std::string v = c.Text("--encoding");
    if (v != "linear" && v != "srgb") throw UsageError("--encoding: '" + v + "' is not linear or srgb");
    o.encoding = v == "srgb" ? config::SRGB : config::LINEAR;
  }
  o.bin = !c.Has("--no-bin");
  o.threshold = c.Has("--threshold");
  return o;
}

}  // namespace

int main(int argc, char** argv) { return RunCommand("camera_map", argc, argv, kSpec, kUsage, ParseArgs, Run); }
