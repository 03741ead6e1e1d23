// camera_separation: the separation table of the probability maps (camera_node/README.md): per
// preset and method, ROC AUC and IoU at the working threshold against the label images.
//
//   camera_separation --dataset NAME=DIR [--dataset NAME=DIR ...] [--model model.pbtxt]
//                     [--frames N] [-o table.md]
//
// Maps are computed as the node does (binned frame, one mapper per camera fed in frame order,
// so GREEN_PCA's smoothing acts) on up to --frames consecutive labelled frames per camera.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "camera_node/probability_map.h"
#include "camera_node/tools/evaluation.h"
#include "common/config.h"

namespace {

using namespace asparagus;
using namespace asparagus::camera;

// Excess green spans about twice the range of -(Cb + Cr) (README).
double kExcessGreenOffset = 12, kExcessGreenGain = 4;
double kNegCbCrGain = 8, kNegCbCrOffset = 5;

struct Method {
  std::string name;
  config::MapMethod method;
  config::MapOptions options;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::pair<std::string, std::string>> datasets;
  std::string model_path, output;
  int frames = 30;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--dataset" && v.find('=') != std::string::npos)
      datasets.emplace_back(v.substr(0, v.find('=')), v.substr(v.find('=') + 1));
    else if (a == "--model") model_path = v;
    else if (a == "--frames") frames = std::stoi(v);
    else if (a == "-o") output = v;
    else {
      std::fprintf(stderr, "camera_separation: bad argument %s\n", a.c_str());
      return 1;
    }
  }
  if (datasets.empty()) {
    std::fprintf(stderr, "usage: camera_separation --dataset NAME=DIR [...] [--model M] "
                         "[--frames N] [-o table.md]\n");
    return 1;
  }
  try {
    std::vector<Method> methods;
    if (const char* e = std::getenv("CHROMA_TUNE")) {  // "gain,offset,exg_gain,exg_offset"
      std::sscanf(e, "%lf,%lf,%lf,%lf", &kNegCbCrGain, &kNegCbCrOffset, &kExcessGreenGain,
                  &kExcessGreenOffset);
    }
    config::MapOptions o;
    o.set_chroma_gain(kNegCbCrGain);
    o.set_chroma_offset(kNegCbCrOffset);
    methods.push_back({"PAPER_PCA", config::PAPER_PCA, o});
    methods.push_back({"GREEN_PCA", config::GREEN_PCA, o});
    o.set_chroma_projection(config::NEG_CB_CR);
    methods.push_back({"CHROMA -(Cb+Cr)", config::CHROMA, o});
    o.set_chroma_projection(config::EXCESS_GREEN);
    o.set_chroma_offset(kExcessGreenOffset);
    o.set_chroma_gain(kExcessGreenGain);
    methods.push_back({"CHROMA 2g-r-b", config::CHROMA, o});
    config::LearnedModel model;
    if (!model_path.empty()) {
      model = LoadConfig<config::LearnedModel>(model_path);
      methods.push_back({"LEARNED", config::LEARNED, config::MapOptions()});
    }
    std::string table =
        "| preset | method | ROC AUC | IoU at working threshold | best IoU (threshold) |\n"
        "|---|---|---|---|---|\n";
    for (const auto& [name, dir] : datasets) {
      std::map<std::string, std::vector<LabelledFrame>> by_camera;
      for (const auto& f : ListLabelledFrames(dir)) by_camera[f.camera_id].push_back(f);
      // Standing spears against soil, weeds and fern; lying spears ignored (ObjectClasses).
      const std::vector<uint8_t> classes = ObjectClasses(dir);
      for (const auto& m : methods) {
        Separation s;
        int working = 0;
        for (const auto& [id, list] : by_camera) {
          ProbabilityMapper mapper(m.method, m.options, &model);
          working = mapper.working_threshold();
          cv::Mat map;
          for (size_t k = 0; k < list.size() && k < static_cast<size_t>(frames); ++k) {
            mapper.Compute(ReadFrame(list[k]), map);
            s.Add(map, LabelsForMap(ReadLabelIds(list[k]), &classes));
          }
        }
        char row[256];
        const int best = s.BestThreshold();
        std::snprintf(row, sizeof row, "| %s | %s | %.3f | %.3f (%d) | %.3f (%d) |\n", name.c_str(),
                      m.name.c_str(), s.RocAuc(), s.IoU(working), working, s.IoU(best), best);
        table += row;
        std::fputs(row, stdout);
        std::fflush(stdout);
      }
    }
    if (!output.empty()) {
      std::ofstream out(output);
      out << table;
      if (!out) throw std::runtime_error(output + ": cannot write");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "camera_separation: %s\n", e.what());
    return 1;
  }
  return 0;
}
