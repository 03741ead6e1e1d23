// The maps against simulator truth: a short farm sequence rendered by sim_render (held out:
// another seed than the model was trained on), every method's ROC AUC against the label images.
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
  for (const auto& f : ListLabelledFrames(dir)) {
    if (f.camera_id != camera)  // one mapper per camera, frames in order
      mapper = std::make_unique<ProbabilityMapper>(method, config::MapOptions(), model), camera = f.camera_id;
    mapper->Compute(ReadFrame(f), map);
    s.Add(map, LabelsForMap(ReadLabelIds(f)));
  }
  return s.RocAuc();
}

TEST(SimTruth, DefaultMethodSeparatesSpearsFromSoil) {
  const std::string dir = ::testing::TempDir() + "/camera_sim_truth";
  const std::string command = std::string(SIM_RENDER) + " --out=" + dir +
                              " --preset=farm --seed=9 --frames=3 --resolution=640x480 --labels"
                              " --threads=2 > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const auto model = LoadConfig<config::LearnedModel>(std::string(MODEL_DIR) + "/learned_sim.pbtxt");
  const double learned = Auc(dir, config::LEARNED, &model);
  const double chroma = Auc(dir, config::CHROMA, nullptr);
  const double paper = Auc(dir, config::PAPER_PCA, nullptr);
  // Floor: held-out farm frames measured 0.954 (README table); 0.90 leaves room for scene
  // variation between seeds and is above the 0.89 the issue measured for plain chroma on photos.
  EXPECT_GT(learned, 0.90);
  EXPECT_GT(chroma, 0.85);
  // The paper's map points its second axis at lighting, not green (issue 4).
  EXPECT_LT(paper, 0.6);
  std::printf("AUC learned %.3f chroma %.3f paper %.3f\n", learned, chroma, paper);
}

}  // namespace
}  // namespace asparagus::camera
