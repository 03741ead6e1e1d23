// The maps against simulator truth: short sequences rendered by sim_render (held out: another
// seed than the model was trained on, and presets it never saw), ROC AUC against the labels.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "camera_node/probability_map.h"
#include "camera_node/tools/evaluation.h"
#include "common/config.h"

namespace asparagus::camera {
namespace {

double Auc(const std::string& dir, config::MapMethod method, const config::LearnedModel* model) {
  Separation s;
  std::string camera;
  std::unique_ptr<ProbabilityMapper> mapper;
  cv::Mat map;
  const std::vector<uint8_t> classes = ObjectClasses(dir);
  for (const auto& f : ListLabelledFrames(dir)) {
    if (f.camera_id != camera) {  // one mapper per camera, frames in order
      config::MapOptions options;
      options.set_input_encoding(f.encoding);
      mapper = std::make_unique<ProbabilityMapper>(method, options, model), camera = f.camera_id;
    }
    mapper->Compute(ReadFrame(f), map);
    s.Add(map, LabelsForMap(ReadLabelIds(f), &classes));
  }
  return s.RocAuc();
}

std::string Render(const std::string& preset) {
  const std::string dir = ::testing::TempDir() + "/camera_sim_truth_" + preset;
  const std::string command = std::string(SIM_RENDER) + " --out=" + dir + " --preset=" + preset +
                              " --seed=9 --frames=3 --rate=5 --resolution=640x480 --labels --threads=2 > /dev/null 2>&1";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return dir;
}

// Held out: seed 9 (the model was trained on seed 3 of lab and farm only). Standing spears
// against soil, weeds, fern stalks and hoses, as in the separation table.
TEST(SimTruth, DefaultMethodSeparatesSpearsFromSoil) {
  const std::string dir = Render("farm");
  const auto model = LoadConfig<config::LearnedModel>(std::string(MODEL_DIR) + "/learned_field.pbtxt");
  const double learned = Auc(dir, config::LEARNED, &model);
  const double chroma = Auc(dir, config::CHROMA, nullptr);
  const double paper = Auc(dir, config::PAPER_PCA, nullptr);
  // Floor: held-out farm frames measured 0.992 (README table, seed 5); 0.95 is the goal.
  EXPECT_GT(learned, 0.95);
  EXPECT_GT(chroma, 0.85);
  // The paper's map points its second axis at lighting, not green (issue 4).
  EXPECT_LT(paper, 0.6);
  std::printf("AUC learned %.3f chroma %.3f paper %.3f\n", learned, chroma, paper);
}

// Two stress presets the model never saw: sRGB JPEG from a photo camera, and wet dark soil with
// spear-coloured weeds and grass (README table, seed 5: 0.992 and 0.973; seed 9 here: 0.993 and
// 0.968).
TEST(SimTruth, DefaultMethodHoldsOnHeldOutStressPresets) {
  const auto model = LoadConfig<config::LearnedModel>(std::string(MODEL_DIR) + "/learned_field.pbtxt");
  for (const char* preset : {"field_jpeg", "field_wet"}) {
    const double learned = Auc(Render(preset), config::LEARNED, &model);
    EXPECT_GT(learned, 0.95) << preset;
    std::printf("%s: AUC learned %.3f\n", preset, learned);
  }
}

}  // namespace
}  // namespace asparagus::camera
