#include "calib_node/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <stdexcept>
#include <utility>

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

TEST(CalibrationTest, TheContractHasTheRigsIntrinsicsAndTheCalibrationsPoses) {
  const config::Rig rig = test::TrueRig();
  Calibration c = NominalCalibration(rig);
  c.version = 4;
  c.stamp_ns = 1'700'000'000'000'000'000;
  c.cameras[1].T_rig_cam.translation() << 0.11, -0.02, 0.63;
  c.cameras[1].reprojection_rms_px = 0.37;
  std::swap(c.cameras[0], c.cameras[2]);  // the contract takes the rig's order
  c.ground_plane = {0.001, -0.002, 0.0005};
  c.quality = {0.41, 0.62, 5000, 4800};
  const RigCalibration r = ToRigCalibration(c, rig, c.stamp_ns + 36'000'000);
  EXPECT_EQ(r.version, 4u);
  EXPECT_EQ(r.stamp_ns, c.stamp_ns);
  EXPECT_EQ(r.apply_from_ns, c.stamp_ns + 36'000'000);
  ASSERT_EQ(r.cameras.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const CameraCalibration& camera = r.cameras[static_cast<size_t>(i)];
    EXPECT_EQ(camera.camera_id, rig.camera(i).id());
    EXPECT_EQ(camera.model.fx_px, rig.camera(i).intrinsics().fx_px());
    EXPECT_EQ(camera.model.distortion[0], rig.camera(i).intrinsics().distortion(0));
    EXPECT_EQ(camera.calibration_version, 4u);
  }
  EXPECT_TRUE(r.cameras[1].T_rig_cam.isApprox(c.cameras[1].T_rig_cam, 1e-15));
  EXPECT_EQ(r.cameras[1].reprojection_rms_px, 0.37);
  EXPECT_EQ(r.ground_plane_rig.b, -0.002);
  EXPECT_EQ(r.ground_plane_rig.c_m, 0.0005);
  EXPECT_DOUBLE_EQ(r.ground_plane_rig.residual_rms_m, 0.00062);
  EXPECT_EQ(r.ground_plane_rig.points_used, 4800u);
  EXPECT_EQ(r.reprojection_rms_px, 0.41);
  c.cameras.pop_back();
  EXPECT_THROW(ToRigCalibration(c, rig, 0), std::invalid_argument);
}

// The mean the calibrator publishes over its last solves: halfway between two calibrations.
TEST(CalibrationTest, MeanOfTwoCalibrationsIsHalfway) {
  const config::Rig rig = test::TrueRig();
  Calibration a = NominalCalibration(rig), b = a;
  a.version = 1;
  b.version = 2;
  b.cameras[0].T_rig_cam.translation() += Eigen::Vector3d(0.002, -0.004, 0.001);
  b.cameras[0].T_rig_cam.linear() =
      b.cameras[0].T_rig_cam.linear() * Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitY()).toRotationMatrix();
  a.ground_plane = {0.002, 0, 0.001};
  b.ground_plane = {-0.002, 0.001, -0.003};
  const Calibration m = MeanCalibration({a, b});
  EXPECT_EQ(m.version, 2u);
  const Eigen::Vector3d expected_t = a.cameras[0].T_rig_cam.translation() + Eigen::Vector3d(0.001, -0.002, 0.0005);
  EXPECT_LT((m.cameras[0].T_rig_cam.translation() - expected_t).norm(), 1e-12);
  const Eigen::Matrix3d expected_R =
      a.cameras[0].T_rig_cam.linear() * Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT(Eigen::AngleAxisd(m.cameras[0].T_rig_cam.linear() * expected_R.transpose()).angle(), 1e-9);
  EXPECT_TRUE(m.cameras[1].T_rig_cam.isApprox(a.cameras[1].T_rig_cam, 1e-12));
  // Small tilts: the mean of the slopes and heights to second order.
  EXPECT_NEAR(m.ground_plane.a, 0, 1e-8);
  EXPECT_NEAR(m.ground_plane.b, 0.0005, 1e-8);
  EXPECT_NEAR(m.ground_plane.c, -0.001, 1e-8);
  EXPECT_DOUBLE_EQ(MeanCalibration({a}).ground_plane.c, a.ground_plane.c);
}

}  // namespace
}  // namespace asparagus::calib
