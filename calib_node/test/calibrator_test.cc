#include "calib_node/calibrator.h"

#include <gtest/gtest.h>

#include "calib_node/test/synthetic.h"
#include "common/rig.h"

namespace asparagus::calib {
namespace {

constexpr double kDeg = M_PI / 180;
using Kind = Update::Kind;

config::CalibSolveOptions Options(const config::Rig& truth) {
  config::CalibSolveOptions o = test::TestSolveOptions();
  // The measured baseline (the rig config's nominal one is off by the mounting errors).
  o.set_baseline_m((ToPose(truth.camera(0).t_rig_cam()).translation() -
                    ToPose(truth.camera(2).t_rig_cam()).translation()).norm());
  return o;
}

Calibration TrueCalibration(const config::Rig& truth) {
  Calibration c = NominalCalibration(truth);
  c.version = 1;
  return c;
}

TEST(CalibratorTest, FirstCalibrationFromPerturbedNominal) {
  const config::Rig truth = test::TrueRig();
  Calibrator calibrator(PerturbedRig(truth, 1.5, 0.01, 3), Options(truth));
  const auto instants = test::MakeInstants(truth, {});
  std::vector<Update> updates;
  for (const auto& i : instants) updates.push_back(calibrator.AddInstant(i));
  EXPECT_EQ(updates[0].kind, Kind::kBuffered);
  ASSERT_EQ(updates.back().kind, Kind::kAccepted) << updates.back().message;
  EXPECT_EQ(calibrator.current().version, 1u);
  EXPECT_EQ(calibrator.current().stamp_ns, instants.back().stamp_ns);
  const test::Errors e = test::Compare(calibrator.current(), truth);
  std::printf("first calibration: position %.3f mm, rotation %.4f deg, normal %.4f deg, height "
              "%.3f mm; %s\n", e.position_m * 1e3, e.rotation_rad / kDeg, e.normal_rad / kDeg,
              e.height_m * 1e3, updates.back().message.c_str());
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  EXPECT_LT(e.normal_rad, 0.1 * kDeg);
  EXPECT_LT(e.height_m, 0.001);
  EXPECT_EQ(calibrator.diagnostics().state, "monitoring");
}

TEST(CalibratorTest, KnockedCameraIsDetectedAndRecoveredWithinTwoInstants) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.num_instants = 6;
  scene.knocked = "cam1";
  scene.knock_instant = 2;  // 1 degree, 5 mm
  const auto instants = test::MakeInstants(truth, scene);
  Calibrator calibrator(truth, Options(truth), TrueCalibration(truth));
  std::vector<Update> updates;
  for (const auto& i : instants) updates.push_back(calibrator.AddInstant(i));
  EXPECT_EQ(updates[0].kind, Kind::kBuffered);
  EXPECT_EQ(updates[1].kind, Kind::kBuffered);
  EXPECT_EQ(updates[2].kind, Kind::kBuffered);  // suspect
  // Confirmed at the second knocked instant and re-solved from the two: 0.4 s at 5 Hz features,
  // 0.6 m of travel at 1.5 m/s.
  ASSERT_EQ(updates[3].kind, Kind::kAccepted) << updates[3].message;
  EXPECT_EQ(calibrator.current().version, 2u);
  const auto knocked = test::KnockedPoses(truth, scene);
  const test::Errors e = test::Compare(calibrator.current(), truth, &knocked);
  std::printf("recovered: position %.3f mm, rotation %.4f deg; %s\n", e.position_m * 1e3,
              e.rotation_rad / kDeg, updates[3].message.c_str());
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  // The cameras that were not knocked are untouched.
  EXPECT_TRUE(calibrator.current().cameras[0].T_rig_cam.isApprox(TrueCalibration(truth).cameras[0].T_rig_cam));
  EXPECT_EQ(updates[4].kind, Kind::kBuffered);
  EXPECT_EQ(calibrator.recovering(), -1);
}

TEST(CalibratorTest, CameraThatNeverSendsKeepsCalibration) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.silent = {"cam2"};
  Calibrator calibrator(truth, Options(truth), TrueCalibration(truth));
  Update last;
  for (const auto& i : test::MakeInstants(truth, scene)) last = calibrator.AddInstant(i);
  ASSERT_EQ(last.kind, Kind::kRejected);
  EXPECT_EQ(last.message, "camera 'cam2' sent no features in 4 instants; calibration kept");
  EXPECT_EQ(calibrator.current().version, 1u);
  EXPECT_EQ(calibrator.diagnostics().rejections, 1);
}

TEST(CalibratorTest, AllFeaturesOnSpearsKeepsCalibration) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.spears_only = true;
  scene.spear_points = 1500;
  Calibrator calibrator(truth, Options(truth), TrueCalibration(truth));
  Update last;
  for (const auto& i : test::MakeInstants(truth, scene)) last = calibrator.AddInstant(i);
  ASSERT_EQ(last.kind, Kind::kRejected);
  EXPECT_NE(last.message.find("calibration kept"), std::string::npos) << last.message;
  std::printf("spears only: %s\n", last.message.c_str());
  EXPECT_EQ(calibrator.current().version, 1u);
}

TEST(CalibratorTest, TooFewFeaturesKeepsCalibration) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.ground_points_per_m = 30;
  scene.spear_points = 0;
  Calibrator calibrator(truth, Options(truth), TrueCalibration(truth));
  Update last;
  for (const auto& i : test::MakeInstants(truth, scene)) last = calibrator.AddInstant(i);
  ASSERT_EQ(last.kind, Kind::kRejected);
  EXPECT_NE(last.message.find("calibration kept"), std::string::npos) << last.message;
  std::printf("too few: %s\n", last.message.c_str());
  EXPECT_EQ(calibrator.current().version, 1u);
}

TEST(CalibratorTest, JumpBeyondAKnockNeedsAgreeingSolves) {
  const config::Rig truth = test::TrueRig();
  // The current calibration says cam1 is 4 degrees off its real pose: more than a knock does.
  Calibration current = TrueCalibration(truth);
  current.cameras[1].T_rig_cam.linear() =
      current.cameras[1].T_rig_cam.linear() * Eigen::AngleAxisd(4 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  config::CalibSolveOptions options = Options(truth);
  options.set_drift_confirm_instants(50);  // full solves only
  options.set_instants_per_solve(2);
  Calibrator calibrator(truth, options, current);
  test::SceneOptions scene;
  scene.num_instants = 6;
  const auto instants = test::MakeInstants(truth, scene);
  std::vector<Update> u;
  for (const auto& i : instants) u.push_back(calibrator.AddInstant(i));
  ASSERT_EQ(u[1].kind, Kind::kRejected);
  EXPECT_NE(u[1].message.find("camera 'cam1' moved"), std::string::npos) << u[1].message;
  EXPECT_NE(u[1].message.find("1 of 3 agreeing solves"), std::string::npos) << u[1].message;
  ASSERT_EQ(u[3].kind, Kind::kRejected) << u[3].message;
  std::printf("%s\n%s\n", u[1].message.c_str(), u[3].message.c_str());
  EXPECT_NE(u[3].message.find("2 of 3 agreeing solves"), std::string::npos) << u[3].message;
  ASSERT_EQ(u[5].kind, Kind::kAccepted) << u[5].message;
  // Two-instant solves follow the rig's bounce over them (0.17 deg wobble), hence 0.3 deg.
  EXPECT_LT(test::Compare(calibrator.current(), truth).rotation_rad, 0.3 * kDeg);
}

}  // namespace
}  // namespace asparagus::calib
