#include "calib_node/calibration.h"

#include <gtest/gtest.h>

#include "calib_node/test/synthetic.h"

namespace asparagus::calib {
namespace {

TEST(CalibrationTest, SaveThenLoadGivesTheSameCalibration) {
  const config::Rig rig = test::TrueRig();
  Calibration c = NominalCalibration(rig);
  c.version = 12;
  c.stamp_ns = 1234567890123;
  c.ground_plane = {0.001, -0.002, 0.0005};
  c.quality = {0.41, 0.62, 5000, 4800};
  c.cameras[1].reprojection_rms_px = 0.4;
  c.cameras[1].observations = 3000;
  const auto loaded = LoadCalibration(SaveCalibration(c), "state.pbtxt", rig);
  ASSERT_TRUE(loaded.ok()) << loaded.reason();
  const Calibration& l = loaded.value();
  EXPECT_EQ(l.version, 12u);
  EXPECT_EQ(l.stamp_ns, 1234567890123);
  EXPECT_DOUBLE_EQ(l.ground_plane.b, -0.002);
  EXPECT_EQ(l.quality.ground_points, 4800);
  EXPECT_EQ(l.cameras[1].observations, 3000);
  for (size_t i = 0; i < c.cameras.size(); ++i) {
    EXPECT_TRUE(l.cameras[i].T_rig_cam.isApprox(c.cameras[i].T_rig_cam, 1e-12));
  }
}

TEST(CalibrationTest, LoadNamesAMissingCamera) {
  const config::Rig rig = test::TrueRig();
  Calibration c = NominalCalibration(rig);
  c.cameras.pop_back();
  const auto loaded = LoadCalibration(SaveCalibration(c), "state.pbtxt", rig);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.reason().find("rig camera 'cam2' is missing"), std::string::npos) << loaded.reason();
}

TEST(CalibrationTest, LoadNamesAnUnknownCameraAndBadText) {
  const config::Rig rig = test::TrueRig();
  Calibration c = NominalCalibration(rig);
  c.cameras[0].camera_id = "camX";
  const auto loaded = LoadCalibration(SaveCalibration(c), "state.pbtxt", rig);
  ASSERT_FALSE(loaded.ok());
  EXPECT_NE(loaded.reason().find("camera 'camX' is not in the rig"), std::string::npos) << loaded.reason();
  const auto garbage = LoadCalibration("version: x", "state.pbtxt", rig);
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.reason().find("state.pbtxt:1"), std::string::npos) << garbage.reason();
}

}  // namespace
}  // namespace asparagus::calib
