// camera_map: the probability map of any image file (PNG, JPEG, ...), with any method, so maps
// can be tried on photos from a real field.
//
//   camera_map <image> --method PAPER_PCA|GREEN_PCA|CHROMA|LEARNED [--model model.pbtxt]
//              [--chroma NEG_CB_CR|EXCESS_GREEN] [--no-bin] [--threshold] -o out.png
//
// The image is binned 2x2 like a camera frame (the LEARNED ridge scale is in binned pixels), so
// the map has half the image's size; --no-bin keeps the image's resolution. --threshold writes
// the map thresholded at the method's working threshold (0 / 255) instead.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <exception>
#include <string>

#include "camera_node/probability_map.h"
#include "common/config.h"

namespace {

int Usage(const std::string& problem) {
  std::fprintf(stderr,
               "camera_map: %s\nusage: camera_map <image> --method PAPER_PCA|GREEN_PCA|CHROMA|"
               "LEARNED [--model model.pbtxt] [--chroma NEG_CB_CR|EXCESS_GREEN] [--no-bin] "
               "[--threshold] -o out.png\n",
               problem.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace asparagus;
  std::string input, output, method_name, model_path, chroma;
  bool bin = true, threshold = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--method") method_name = value();
      else if (a == "--model") model_path = value();
      else if (a == "--chroma") chroma = value();
      else if (a == "-o") output = value();
      else if (a == "--no-bin") bin = false;
      else if (a == "--threshold") threshold = true;
      else if (!a.empty() && a[0] == '-') return Usage("unknown option " + a);
      else if (input.empty()) input = a;
      else return Usage("more than one input image");
    } catch (const std::exception& e) {
      return Usage(e.what());
    }
  }
  if (input.empty() || output.empty() || method_name.empty())
    return Usage("an input image, --method and -o are required");
  config::MapMethod method;
  if (!config::MapMethod_Parse(method_name, &method) || method == config::MAP_METHOD_UNSPECIFIED)
    return Usage("unknown method '" + method_name + "'");
  config::MapOptions options;
  if (!chroma.empty()) {
    config::ChromaProjection projection;
    if (!config::ChromaProjection_Parse(chroma, &projection))
      return Usage("unknown chroma projection '" + chroma + "'");
    options.set_chroma_projection(projection);
  }
  try {
    config::LearnedModel model;
    if (method == config::LEARNED) {
      if (model_path.empty()) return Usage("--method LEARNED needs --model");
      model = LoadConfig<config::LearnedModel>(model_path);
    }
    const cv::Mat bgr = cv::imread(input, cv::IMREAD_COLOR);
    if (bgr.empty()) {
      std::fprintf(stderr, "camera_map: cannot read image '%s'\n", input.c_str());
      return 1;
    }
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    camera::ProbabilityMapper mapper(method, options, &model);
    cv::Mat map;
    if (bin) {
      camera::Frame frame;
      frame.camera_id = input;
      frame.pixel_format = config::RGB8;
      frame.raw = rgb(cv::Rect(0, 0, rgb.cols & ~1, rgb.rows & ~1));
      mapper.Compute(frame, map);
    } else {
      mapper.ComputeRgb(rgb, map);
    }
    if (threshold) cv::threshold(map, map, mapper.working_threshold() - 1, 255, cv::THRESH_BINARY);
    if (!cv::imwrite(output, map)) {
      std::fprintf(stderr, "camera_map: cannot write '%s'\n", output.c_str());
      return 1;
    }
    std::printf("%s: %dx%d map, method %s, working threshold %d\n", output.c_str(), map.cols,
                map.rows, method_name.c_str(), mapper.working_threshold());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "camera_map: %s\n", e.what());
    return 1;
  }
  return 0;
}
