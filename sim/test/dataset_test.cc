#include "sim/dataset.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "sim/sequence.h"
#include "sim/test/test_util.h"
#include "sim/truth.h"

namespace asparagus::sim {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sim_dataset_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

TEST(Dataset, WrittenAndReadBack) {
  for (config::PixelFormat format : {config::BAYER_RG8, config::RGB8}) {
    SimOptions o = PresetOptions("farm");
    o.rig.num_cameras = 2;
    o.rig.width_px = 96;
    o.rig.height_px = 72;
    o.rig.pixel_format = format;
    o.num_frames = 4;
    o.render.labels = true;
    o.motion.drops.push_back({1, 2});
    const Simulation sim = MakeSimulation(o);
    const Renderer renderer(sim.scene, sim.rig, o.render);
    const std::string dir = TempDir(std::to_string(format));
    std::vector<std::vector<CameraImage>> rendered;
    {
      DatasetWriter writer(dir, sim.rig, true);
      for (const FrameState& f : sim.frames) {
        rendered.push_back(renderer.RenderAll(f));
        writer.WriteFrame(f, rendered.back());
      }
      writer.Finish(MakeTruth(sim));
    }
    const Dataset d = ReadDataset(dir);
    EXPECT_EQ(d.rig.camera_size(), 2);
    EXPECT_EQ(d.rig.camera(0).dataset().path(), ".");
    EXPECT_EQ(d.rig.camera(1).intrinsics().fx_px(), sim.rig.camera(1).intrinsics().fx_px());
    ASSERT_EQ(d.rows.size(), 4u);
    EXPECT_EQ(d.truth.object_size(), static_cast<int>(sim.scene.objects.size()));
    EXPECT_EQ(d.truth.frame_size(), 4);
    EXPECT_FALSE(d.truth.frame(2).camera(1).delivered());
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(d.rows[i].frame_index, i);
      EXPECT_EQ(d.rows[i].trigger_stamp_ns, sim.frames[i].stamp_ns);
      EXPECT_TRUE(d.rows[i].T_field_rig.isApprox(sim.frames[i].T_field_rig, 1e-9));
      EXPECT_EQ(d.rows[i].delivered_mask, i == 2 ? 1u : 3u);
      for (int c = 0; c < 2; ++c) {
        const cv::Mat raw = ReadFrameImage(d, c, i);
        if (i == 2 && c == 1) {
          EXPECT_TRUE(raw.empty());
          EXPECT_FALSE(fs::exists(FramePath(dir, "cam1", 2)));
          continue;
        }
        EXPECT_EQ(testing::ImageHash(raw), testing::ImageHash(rendered[i][c].raw)) << "frame " << i << " camera " << c;
        EXPECT_EQ(testing::ImageHash(ReadLabelImage(d, c, i)), testing::ImageHash(rendered[i][c].labels));
      }
    }
    fs::remove_all(dir);
  }
}

TEST(Dataset, MissingFilesAreNamed) {
  const std::string dir = TempDir("missing");
  fs::create_directories(dir);
  try {
    ReadDataset(dir);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("rig.pbtxt"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace asparagus::sim
