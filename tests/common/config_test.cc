// The configuration loader: valid files load; every kind of bad file is rejected with a message
// naming file, line, field and reason.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "common/config.h"
#include "common/rig.h"

namespace asparagus {
namespace {

// One camera looking straight down from 0.6 m (rotation of pi about x).
const char* kValidRig = R"(camera {
  id: "cam0"
  aravis { serial: "SIM-0" }
  width_px: 640
  height_px: 480
  pixel_format: BAYER_RG8
  intrinsics { fx_px: 600 fy_px: 600 cx_px: 320 cy_px: 240 distortion: [-0.1, 0.01, 0, 0, 0] }
  T_rig_cam { translation_m { x: 0 y: 0 z: 0.6 } rotation { w: 0 x: 1 y: 0 z: 0 } }
}
ground_region { x_min_m: -0.5 x_max_m: 0.5 y_min_m: -0.4 y_max_m: 0.4 resolution_m_per_px: 0.001 }
harvest_window { min_height_m: 0.2 max_height_m: 0.25 }
cutter { x_m: -0.8 cut_height_m: 0.02 cycle_time_s: 0.3 }
trigger_rate_hz: 55
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The error text of parsing `text` as a rig, or "" when it is accepted.
std::string RigError(const std::string& text) {
  try {
    ParseConfig<config::Rig>(text, "rig.pbtxt", &CheckRig);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, ValidRigLoads) {
  const config::Rig rig = ParseConfig<config::Rig>(kValidRig, "rig.pbtxt", &CheckRig);
  ASSERT_EQ(rig.camera_size(), 1);
  EXPECT_EQ(rig.camera(0).id(), "cam0");
  EXPECT_DOUBLE_EQ(rig.camera(0).intrinsics().distortion(0), -0.1);
  const GroundGrid grid = ToGroundGrid(rig.ground_region());
  EXPECT_EQ(grid.width_px, 1000);
  EXPECT_EQ(grid.height_px, 800);
  const Pose3 T_rig_cam = ToPose(rig.camera(0).t_rig_cam());
  // The optical axis points down.
  EXPECT_NEAR((T_rig_cam.linear() * Eigen::Vector3d::UnitZ()).z(), -1, 1e-12);
}

TEST(ConfigTest, SyntaxErrorNamesLineAndColumn) {
  const std::string e = RigError(Replace(kValidRig, "width_px: 640", "width_px 640 640"));
  EXPECT_NE(e.find("rig.pbtxt:4:"), std::string::npos) << e;
}

TEST(ConfigTest, UnknownFieldIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "width_px: 640", "widht_px: 640"));
  EXPECT_NE(e.find("rig.pbtxt:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("widht_px"), std::string::npos) << e;
}

TEST(ConfigTest, MissingRequiredFieldIsNamedWithItsPath) {
  const std::string e = RigError(Replace(kValidRig, "fx_px: 600 ", ""));
  EXPECT_NE(e.find("camera[0].intrinsics.fx_px: required field is missing"), std::string::npos) << e;
  // Reported at the line of the message that lacks it.
  EXPECT_NE(e.find("rig.pbtxt:7:"), std::string::npos) << e;
}

TEST(ConfigTest, OutOfRangeValueIsNamedWithLineAndValue) {
  const std::string e = RigError(Replace(kValidRig, "fy_px: 600", "fy_px: -600"));
  EXPECT_NE(e.find("rig.pbtxt:7:"), std::string::npos) << e;
  EXPECT_NE(e.find("camera[0].intrinsics.fy_px: must be > 0, got -600"), std::string::npos) << e;
}

TEST(ConfigTest, RepeatedCountIsChecked) {
  const std::string e = RigError(Replace(kValidRig, "[-0.1, 0.01, 0, 0, 0]", "[-0.1, 0.01]"));
  EXPECT_NE(e.find("camera[0].intrinsics.distortion: needs at least 5 entries, has 2"), std::string::npos) << e;
}

TEST(ConfigTest, RepeatedElementOutOfRangeIsNamedWithItsIndex) {
  const std::string e = RigError(Replace(kValidRig, "[-0.1, 0.01, 0, 0, 0]", "[-0.1, 0.01, 0, 0, 50]"));
  EXPECT_NE(e.find("camera[0].intrinsics.distortion[4]: must be <= 10, got 50"), std::string::npos) << e;
}

TEST(ConfigTest, NonFiniteNumberIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "trigger_rate_hz: 55", "trigger_rate_hz: inf"));
  EXPECT_NE(e.find("trigger_rate_hz: must be a finite number"), std::string::npos) << e;
}

TEST(ConfigTest, UnsetEnumIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "pixel_format: BAYER_RG8", "pixel_format: PIXEL_FORMAT_UNSPECIFIED"));
  EXPECT_NE(e.find("camera[0].pixel_format: must be set"), std::string::npos) << e;
}

TEST(ConfigTest, EveryProblemIsReportedAtOnce) {
  std::string text = Replace(kValidRig, "fy_px: 600", "fy_px: 0");
  text = Replace(text, "trigger_rate_hz: 55", "trigger_rate_hz: 5000");
  text = Replace(text, "cycle_time_s: 0.3", "");
  const std::string e = RigError(text);
  EXPECT_NE(e.find("fy_px"), std::string::npos) << e;
  EXPECT_NE(e.find("trigger_rate_hz: must be <= 1000"), std::string::npos) << e;
  EXPECT_NE(e.find("cutter.cycle_time_s: required field is missing"), std::string::npos) << e;
}

TEST(ConfigTest, DuplicateCameraIdIsRejected) {
  const std::string rig = kValidRig;
  const size_t end = rig.find("ground_region");
  const std::string second = Replace(rig.substr(0, end), "SIM-0", "SIM-1");
  const std::string e = RigError(second + rig);
  EXPECT_NE(e.find("camera[1].id: camera id 'cam0' is used twice"), std::string::npos) << e;
  EXPECT_NE(e.find("rig.pbtxt:11:"), std::string::npos) << e;
}

TEST(ConfigTest, CameraWithoutSourceIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "aravis { serial: \"SIM-0\" }", ""));
  EXPECT_NE(e.find("camera[0]: camera 'cam0' needs a source"), std::string::npos) << e;
}

TEST(ConfigTest, AravisSourceNeedsSerialOrAddress) {
  const std::string e = RigError(Replace(kValidRig, "aravis { serial: \"SIM-0\" }", "aravis { }"));
  EXPECT_NE(e.find("camera[0].aravis: give the camera's serial or address"), std::string::npos) << e;
}

TEST(ConfigTest, NonUnitQuaternionIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "rotation { w: 0 x: 1", "rotation { w: 0.5 x: 1"));
  EXPECT_NE(e.find("camera[0].T_rig_cam.rotation: quaternion must have unit norm"), std::string::npos) << e;
}

TEST(ConfigTest, CameraBelowGroundIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "z: 0.6", "z: -0.6"));
  EXPECT_NE(e.find("camera[0].T_rig_cam.translation_m.z: camera must be above the ground"), std::string::npos) << e;
}

TEST(ConfigTest, EmptyGroundRegionIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "x_max_m: 0.5", "x_max_m: -0.5"));
  EXPECT_NE(e.find("ground_region.x_max_m: must be greater than x_min_m"), std::string::npos) << e;
}

TEST(ConfigTest, GroundRegionSideBeyond16BitsIsRejected) {
  // 20 m x 0.2 m at 0.3 mm: 44 Mpx, under the size limit, but 66667 px long.
  const std::string e = RigError(Replace(kValidRig, "x_min_m: -0.5 x_max_m: 0.5 y_min_m: -0.4 y_max_m: 0.4 resolution_m_per_px: 0.001",
                                         "x_min_m: -10 x_max_m: 10 y_min_m: -0.1 y_max_m: 0.1 resolution_m_per_px: 0.0003"));
  EXPECT_NE(e.find("ground tile side (region and tile margin) would exceed 65535 px"), std::string::npos) << e;
}

TEST(ConfigTest, TilesSpanTheRegionAndItsMargin) {
  const config::Rig rig = ParseConfig<config::Rig>(
      Replace(kValidRig, "resolution_m_per_px: 0.001", "resolution_m_per_px: 0.001 tile_margin_m: 0.1004"), "rig.pbtxt",
      &CheckRig);
  const GroundGrid region = ToGroundGrid(rig.ground_region()), tiles = ToTileGrid(rig.ground_region());
  EXPECT_EQ(region.width_px, 1000);
  EXPECT_EQ(tiles.width_px, 1200);  // the margin rounds to whole pixels, 100 on each side
  EXPECT_EQ(tiles.height_px, 1000);
  EXPECT_DOUBLE_EQ(tiles.origin_x_m, -0.6);
  EXPECT_DOUBLE_EQ(tiles.origin_y_m, -0.5);
  EXPECT_DOUBLE_EQ(tiles.resolution_m_per_px, 0.001);
}

TEST(ConfigTest, TileMarginBeyond16BitsIsRejected) {
  // 13 m at 0.2 mm is 65000 px, within 16 bits; with its 0.5 m margins, 70000.
  const std::string e = RigError(Replace(kValidRig, "x_min_m: -0.5 x_max_m: 0.5 y_min_m: -0.4 y_max_m: 0.4 resolution_m_per_px: 0.001",
                                         "x_min_m: -6.5 x_max_m: 6.5 y_min_m: -0.1 y_max_m: 0.1 resolution_m_per_px: 0.0002 tile_margin_m: 0.5"));
  EXPECT_NE(e.find("ground tile side (region and tile margin) would exceed 65535 px"), std::string::npos) << e;
}

TEST(ConfigTest, InvertedHarvestWindowIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "max_height_m: 0.25", "max_height_m: 0.15"));
  EXPECT_NE(e.find("harvest_window.max_height_m: must be greater than min_height_m"), std::string::npos) << e;
}

TEST(ConfigTest, PrincipalPointOutsideImageIsRejected) {
  const std::string e = RigError(Replace(kValidRig, "cx_px: 320", "cx_px: 6400"));
  EXPECT_NE(e.find("camera[0].intrinsics.cx_px: principal point must lie inside the image width 640"), std::string::npos) << e;
}

TEST(ConfigTest, MissingFileIsAConfigError) {
  try {
    LoadRig("/nonexistent/rig.pbtxt");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/rig.pbtxt: cannot open"), std::string::npos);
  }
}

TEST(ConfigTest, FileIsReadAndNamedInErrors) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("asparagus_config_test_" + std::to_string(::getpid()) + ".pbtxt")).string();
  std::ofstream(path) << Replace(kValidRig, "fx_px: 600", "fx_px: 0");
  try {
    LoadRig(path);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":7:"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(ConfigTest, RelativePathsAreRelativeToTheConfigFile) {
  EXPECT_EQ(ResolveConfigPath("/etc/asparagus/camera.pbtxt", "rig.pbtxt"), "/etc/asparagus/rig.pbtxt");
  EXPECT_EQ(ResolveConfigPath("/etc/asparagus/camera.pbtxt", "../dds/qos.xml"), "/etc/dds/qos.xml");
  EXPECT_EQ(ResolveConfigPath("/etc/asparagus/camera.pbtxt", "/opt/rig.pbtxt"), "/opt/rig.pbtxt");
}

}  // namespace
}  // namespace asparagus
