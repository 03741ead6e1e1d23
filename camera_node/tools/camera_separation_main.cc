// camera_separation: the separation table of the probability maps (camera_node/README.md): per
// labelled source and method, ROC AUC and IoU at the working threshold against the labels.
//
//   camera_separation [--dataset NAME=DIR ...] [--images NAME=IMAGES_DIR:MASKS_DIR ...]
//                     [--encoding linear|srgb] [--model model.pbtxt ...] [--frames N] [-o table.md]
//
// Sources: simulator datasets (sim/README.md, encoding from their rig) and folders of labelled
// photos (masks: PNG of the image's name, 255 spear, 0 background, 128 ignore; encoding
// --encoding, default srgb). Maps are computed as the node does (binned frame, one mapper per
// camera fed in frame order, so GREEN_PCA's smoothing acts) on up to --frames consecutive
// labelled frames per camera. Each --model adds a LEARNED row named by its file.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "camera_node/probability_map.h"
#include "camera_node/tools/evaluation.h"
#include "common/config.h"
#include "common/node_main.h"

namespace {

using namespace asparagus;
using namespace asparagus::camera;

// Excess green spans about twice the range of -(Cb + Cr) (README).
constexpr double kExcessGreenOffset = 12, kExcessGreenGain = 4;

struct Method {
  std::string name;
  config::MapMethod method;
  config::MapOptions options;
  config::LearnedModel model;
};

struct Source {
  std::string name;
  std::string dir;                      // a dataset, or
  std::vector<LabelledImage> images;    // labelled photos
};

// One labelled frame: its frame, its binned labels, which mapper (camera) it goes to.
struct Item {
  Frame frame;
  cv::Mat labels;
  std::string camera;
  config::ColourEncoding encoding;
};

std::vector<Item> Items(const Source& source, int frames, config::ColourEncoding photo_encoding) {
  std::vector<Item> items;
  if (source.dir.empty()) {
    for (const auto& image : source.images)
      items.push_back({ReadImageFrame(image), ReadMaskForMap(image), image.image_path, photo_encoding});
    return items;
  }
  std::map<std::string, int> taken;
  const std::vector<uint8_t> classes = ObjectClasses(source.dir);
  for (const auto& f : ListLabelledFrames(source.dir))  // camera, then frame order
    if (taken[f.camera_id]++ < frames)
      items.push_back({ReadFrame(f), LabelsForMap(ReadLabelIds(f), &classes), f.camera_id, f.encoding});
  return items;
}

std::vector<Method> Methods(const std::vector<std::string>& models) {
  std::vector<Method> methods;
  config::MapOptions o;
  methods.push_back({"PAPER_PCA", config::PAPER_PCA, o, {}});
  methods.push_back({"GREEN_PCA", config::GREEN_PCA, o, {}});
  o.set_chroma_projection(config::NEG_CB_CR);
  methods.push_back({"CHROMA -(Cb+Cr)", config::CHROMA, o, {}});
  o.set_chroma_projection(config::EXCESS_GREEN);
  o.set_chroma_offset(kExcessGreenOffset);
  o.set_chroma_gain(kExcessGreenGain);
  methods.push_back({"CHROMA 2g-r-b", config::CHROMA, o, {}});
  for (const auto& path : models) {
    const std::string file = path.substr(path.find_last_of('/') + 1);
    methods.push_back({"LEARNED " + file.substr(0, file.rfind('.')), config::LEARNED, config::MapOptions(),
                       LoadConfig<config::LearnedModel>(path)});
  }
  return methods;
}

constexpr const char* kUsage =
    "usage: camera_separation [--dataset NAME=DIR ...] [--images NAME=IMAGES_DIR:MASKS_DIR ...] "
    "[--encoding linear|srgb] [--model M ...] [--frames N] [-o table.md]\n";

int Usage(const std::string& problem) {
  std::fprintf(stderr, "camera_separation: %s\n%s", problem.c_str(), kUsage);
  return 2;
}

int Run(int argc, char** argv) {
  std::vector<Source> sources;
  std::vector<std::string> models;
  std::string output;
  int frames = 30;
  config::ColourEncoding photo_encoding = config::SRGB;
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (i + 1 >= argc) return Usage(a + " needs a value");
    const std::string v = argv[i + 1];
    const size_t eq = v.find('=');
    if (a == "--dataset" && eq != std::string::npos) {
      sources.push_back({v.substr(0, eq), v.substr(eq + 1), {}});
    } else if (a == "--images" && eq != std::string::npos && v.find(':', eq) != std::string::npos) {
      const size_t colon = v.find(':', eq);
      sources.push_back({v.substr(0, eq), "", ListLabelledImages(v.substr(eq + 1, colon - eq - 1), v.substr(colon + 1))});
    } else if (a == "--encoding" && (v == "linear" || v == "srgb")) {
      photo_encoding = v == "srgb" ? config::SRGB : config::LINEAR;
    } else if (a == "--model") {
      models.push_back(v);
    } else if (a == "--frames") {
      frames = std::stoi(v);
    } else if (a == "-o") {
      output = v;
    } else {
      return Usage("bad argument " + a + " " + v);
    }
  }
  if (sources.empty()) return Usage("give at least one --dataset or --images");
  const std::vector<Method> methods = Methods(models);
  std::string table =
      "| source | method | ROC AUC | IoU at working threshold | best IoU (threshold) |\n"
      "|---|---|---|---|---|\n";
  for (const auto& source : sources) {
    const std::vector<Item> items = Items(source, frames, photo_encoding);
    for (const auto& m : methods) {
      Separation s;
      int working = 0;
      std::string camera;
      std::unique_ptr<ProbabilityMapper> mapper;
      cv::Mat map;
      for (const auto& item : items) {
        if (!mapper || item.camera != camera) {  // one mapper per camera, frames in order
          config::MapOptions options = m.options;
          options.set_input_encoding(item.encoding);
          mapper = std::make_unique<ProbabilityMapper>(m.method, options, &m.model);
          camera = item.camera;
          working = mapper->working_threshold();
        }
        mapper->Compute(item.frame, map);
        s.Add(map, item.labels);
      }
      char row[256];
      const int best = s.BestThreshold();
      std::snprintf(row, sizeof row, "| %s | %s | %.3f | %.3f (%d) | %.3f (%d) |\n", source.name.c_str(),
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
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return asparagus::RunMain("camera_separation", [&] { return Run(argc, argv); });
}
