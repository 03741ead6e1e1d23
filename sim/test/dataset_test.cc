#include "sim/dataset.h"
#include "sim/dataset_writer.h"

#include <gtest/gtest.h>

#include <google/protobuf/text_format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/config.h"
#include "common/rig.h"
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

// A small rendered dataset (2 cameras, 96x72, 4 frames) that CheckDataset accepts.
std::string SmallDataset(const std::string& name) {
  SimOptions o = PresetOptions("farm");
  o.rig.num_cameras = 2;
  o.rig.width_px = 96;
  o.rig.height_px = 72;
  o.num_frames = 4;
  const Simulation sim = MakeSimulation(o);
  const Renderer renderer(sim.scene, sim.rig, o.render);
  const std::string dir = TempDir(name);
  DatasetWriter writer(dir, sim.rig, false);
  for (const FrameState& f : sim.frames) writer.WriteFrame(f, renderer.RenderAll(f));
  writer.Finish(MakeTruth(sim));
  return dir;
}

std::string Problems(const std::string& dir) {
  try {
    CheckDataset(dir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

void Replace(const std::string& path, const std::string& from, const std::string& to) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from << " not in " << path;
  s.replace(at, from.size(), to);
  std::ofstream(path) << s;
}

// Each bad file of a dataset a user brings is named with its line and problem.
TEST(Dataset, CheckNamesEveryProblemWithItsFileAndLine) {
  const std::string dir = SmallDataset("check");
  EXPECT_EQ(Problems(dir), "");
  const std::string csv = dir + "/frames.csv";
  {
    std::ifstream in(csv);
    std::string header, row1, row2;
    std::getline(in, header);
    std::getline(in, row1);
    std::getline(in, row2);
    std::string rest((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    // Row 2 (line 3) loses its second cell's number; row 3 (line 4) repeats row 1's stamp.
    const size_t comma = row2.find(',');
    row2 = row2.substr(0, comma + 1) + "12x" + row2.substr(row2.find(',', comma + 1));
    std::ofstream(csv) << header << "\n" << row1 << "\n" << row2 << "\n" << rest;
  }
  fs::remove(FramePath(dir, "cam1", 3));
  std::string p = Problems(dir);
  EXPECT_NE(p.find(csv + ":3: column 'trigger_stamp_ns': not a number: '12x'"), std::string::npos) << p;
  EXPECT_NE(p.find(FramePath(dir, "cam1", 3) + ": missing: frames.csv delivers frame 3 of camera 'cam1'"),
            std::string::npos)
      << p;
  // A header without a needed column.
  Replace(csv, "qw,", "qq,");
  p = Problems(dir);
  EXPECT_NE(p.find(csv + ":1: no column 'qw' in the header"), std::string::npos) << p;
  fs::remove_all(dir);
}

TEST(Dataset, CheckWantsTruthWithObjectsAndCamerasThatSeeTheRegion) {
  const std::string dir = SmallDataset("truth");
  // A truth without objects, and a camera turned away from the ground (T_rig_cam flipped).
  {
    truth::Truth truth;
    ParseConfig([&] {
      std::ifstream in(dir + "/truth.pbtxt");
      std::stringstream s;
      s << in.rdbuf();
      return s.str();
    }(), "truth", &truth);
    truth.clear_object();
    std::string text;
    google::protobuf::TextFormat::PrintToString(truth, &text);
    std::ofstream(dir + "/truth.pbtxt") << text;
  }
  config::Rig rig = LoadRig(dir + "/rig.pbtxt");
  rig.mutable_camera(1)->mutable_t_rig_cam()->mutable_translation_m()->set_x(100);
  std::string text;
  google::protobuf::TextFormat::PrintToString(rig, &text);
  std::ofstream(dir + "/rig.pbtxt") << text;
  const std::string p = Problems(dir);
  EXPECT_NE(p.find(dir + "/truth.pbtxt: no objects"), std::string::npos) << p;
  EXPECT_NE(p.find(dir + "/rig.pbtxt: camera 'cam1' does not see the ground region"), std::string::npos) << p;
  EXPECT_EQ(p.find("'cam0' does not see"), std::string::npos) << p;
  fs::remove(dir + "/truth.pbtxt");
  EXPECT_NE(Problems(dir).find("truth.pbtxt: missing"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Dataset, FramesCsvFromTextGivesRowsOrNamesTheLine) {
  const std::vector<DatasetRow> rows = ParseFramesCsv(
      "frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz,delivered_mask\n"
      "3,1000,0.5,-0.25,0,1,0,0,0,5\r\n",
      "mem.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].frame_index, 3);
  EXPECT_EQ(rows[0].trigger_stamp_ns, 1000);
  EXPECT_EQ(rows[0].T_field_rig.translation(), Eigen::Vector3d(0.5, -0.25, 0));
  EXPECT_EQ(rows[0].delivered_mask, 5u);
  try {
    ParseFramesCsv("frame_index,trigger_stamp_ns,x_m,y_m,z_m,qw,qx,qy,qz\n1,2,0,0,0,1,0,0,x\n", "mem.csv");
    FAIL() << "accepted a cell that is not a number";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "mem.csv:2: column 'qz': not a number: 'x'\n");
  }
}

TEST(Dataset, PngHeaderFromTheFirstBytes) {
  // The signature, IHDR's length and type, 640 x 480, 8-bit, colour type 2 (RGB).
  std::string png("\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\0\0\x02\x80\0\0\x01\xe0\x08\x02", 26);
  const std::optional<PngHeader> h = ReadPngHeader(png);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->width_px, 640u);
  EXPECT_EQ(h->height_px, 480u);
  EXPECT_EQ(h->bit_depth, 8);
  EXPECT_EQ(h->colour_type, 2);
  EXPECT_FALSE(ReadPngHeader(png.substr(0, 25)));  // too short
  png[1] = 'Q';
  EXPECT_FALSE(ReadPngHeader(png));  // no PNG signature
}

}  // namespace
}  // namespace asparagus::sim
