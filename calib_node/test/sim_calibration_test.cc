// The calibrator on features of rendered simulator images, against simulator truth (issue 7's
// accuracy): first calibration from a perturbed nominal on the lab and farm presets, a knocked
// camera's recovery, bad inputs that must keep the last good calibration, and offline intrinsics
// from the simulator's board sequence.
//
// Images: 1024 x 768 BAYER_RG8 turned grey as camera_node does (see test::RenderedOptions),
// features with the deployed camera_node options, 5 Hz feature instants (every 11th frame at
// 55 Hz), rig at 1.5 m/s, calib_node's deployed solve options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "calib_node/calibrator.h"
#include "calib_node/intrinsics.h"
#include "calib_node/test/rendered.h"
#include "calib_node/test/synthetic.h"
#include "common/rig.h"
#include "sim/render.h"
#include "sim/sequence.h"

namespace asparagus::calib {
namespace {

constexpr double kDeg = M_PI / 180;
constexpr int kBoardViews = 20;
// The deployed calib_node publishes the mean of the last 5 solves of 8 instants
// (RenderedSolveOptions).
constexpr int kSolves = 5;
constexpr int kInstantsPerSolve = 8;
using Kind = Update::Kind;

void Print(const std::string& what, const test::Errors& e, const Update& u) {
  std::printf("%s: position %.3f mm, rotation %.4f deg, ground normal %.4f deg, height %.3f mm; %s\n",
              what.c_str(), e.position_m * 1e3, e.rotation_rad / kDeg, e.normal_rad / kDeg,
              e.height_m * 1e3, u.message.c_str());
}

Calibration TrueCalibration(const config::Rig& truth) {
  Calibration c = NominalCalibration(truth);
  c.version = 1;
  return c;
}

// The calibrator from the rig config displaced by 1.5 deg and 10 mm per camera, fed 40 instants
// at 5 Hz (five solves of 8, 11.7 m of bed at 1.5 m/s) of the deployed path: BAYER_RG8 frames at
// 1024 x 768 turned grey as camera_node does, its feature options, calib_node's deployed solve
// options (the published calibration is the mean of the last 5 solves). The sequence is rendered
// once and fed to three starts; compared with the true rig after each solve (printed), the worst
// of the three starts after the fifth.
test::Errors Calibrate(const std::string& preset) {
  test::RenderedOptions ro;
  ro.preset = preset;
  ro.bayer = true;
  ro.num_instants = kSolves * kInstantsPerSolve;
  const test::Rendered r = test::RenderInstants(ro);
  EXPECT_EQ(test::RenderedSolveOptions(r.truth).instants_per_solve(), kInstantsPerSolve);
  // The floor set by the rig's bumps: the truth's rig frame is the rig at rest, the solves can
  // only find the mean ground under it over their instants.
  Eigen::Vector3d n_mean = Eigen::Vector3d::Zero();
  for (const Pose3& T_field_rig : r.T_field_rig) n_mean += T_field_rig.linear().row(2).transpose();
  std::printf("%s: mean ground under the rig over the instants tilted %.4f deg\n", preset.c_str(),
              std::acos(n_mean.normalized().z()) / kDeg);
  test::Errors worst;
  for (uint32_t seed : {1u, 2u, 3u}) {
    Calibrator calibrator(PerturbedRig(r.truth, 1.5, 0.01, seed), test::RenderedSolveOptions(r.truth));
    int accepted = 0;
    for (const InstantFeatures& i : r.instants) {
      const Update u = calibrator.AddInstant(i);
      if (u.kind == Kind::kBuffered) continue;
      if (u.kind == Kind::kAccepted) ++accepted;
      Print(preset + " start " + std::to_string(seed) + " version " + std::to_string(calibrator.current().version),
            test::Compare(calibrator.current(), r.truth), u);
    }
    // Every solve accepted: the last version is the mean of them all.
    EXPECT_EQ(accepted, kSolves) << "start " << seed << ": " << calibrator.diagnostics().last_rejection;
    EXPECT_EQ(calibrator.current().version, static_cast<uint32_t>(kSolves));
    const test::Errors e = test::Compare(calibrator.current(), r.truth);
    worst.position_m = std::max(worst.position_m, e.position_m);
    worst.rotation_rad = std::max(worst.rotation_rad, e.rotation_rad);
    worst.normal_rad = std::max(worst.normal_rad, e.normal_rad);
    worst.height_m = std::max(worst.height_m, e.height_m);
  }
  std::printf("%s worst of 3 starts: position %.3f mm, rotation %.4f deg, ground normal %.4f deg, height %.3f mm\n",
              preset.c_str(), worst.position_m * 1e3, worst.rotation_rad / kDeg, worst.normal_rad / kDeg,
              worst.height_m * 1e3);
  return worst;
}

TEST(SimCalibrationTest, LabCalibrationFromPerturbedNominal) {
  const test::Errors e = Calibrate("lab");
  // Measured (worst of 3 starts, version 5): 0.64 mm, 0.058 deg, 0.052 deg, 0.62 mm.
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  EXPECT_LT(e.normal_rad, 0.1 * kDeg);
  EXPECT_LT(e.height_m, 0.001);
}

TEST(SimCalibrationTest, FarmCalibrationFromPerturbedNominal) {
  const test::Errors e = Calibrate("farm");
  // Measured (worst of 3 starts, version 5): 0.53 mm, 0.071 deg, 0.053 deg, 0.52 mm. Single solves
  // are not within the goals here (version 1: 1.17-1.55 mm, 0.12-0.16 deg): the farm's clutter
  // leaves 900-1500 points per solve, and one solve's error is the noise of which soil keypoints
  // matched over its 2 m of bed; the mean of five reaches them (version 3 still 1.54 mm on start 1).
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  EXPECT_LT(e.normal_rad, 0.1 * kDeg);
  EXPECT_LT(e.height_m, 0.001);
}

// Camera 1 knocked by 1 deg and 5 mm at 1.0 s, rig at 1.5 m/s, calibrator monitoring the true
// calibration. Bound (calibrator.h): max(drift_confirm_instants = 2, recovery_instants = 3)
// feature instants after the knock, the first of them up to one period after it: at most
// 3 periods, 0.6 s at 5 Hz (1.5 s at camera_node's deployed 2 Hz), well inside issue 7's 5 s.
TEST(SimCalibrationTest, KnockedCameraIsRecoveredWithinBound) {
  test::RenderedOptions ro;
  ro.preset = "lab";
  ro.bayer = true;
  ro.num_instants = 12;
  const double knock_s = 1.0;
  sim::Knock knock;
  knock.camera = 1;
  knock.time_s = knock_s;
  knock.rotation_deg = Eigen::Vector3d(0.6, -0.8, 0);  // 1 deg
  knock.translation_m = Eigen::Vector3d(0.003, 0, 0.004);  // 5 mm
  ro.knocks = {knock};
  const test::Rendered r = test::RenderInstants(ro);
  config::CalibSolveOptions options = test::RenderedSolveOptions(r.truth);
  // Triangulated soil scatters by 1.5 mm RMS about its plane (clods, 2 mm pixels at 0.75 m): with
  // the 3 mm band 58 % of the points of 3 instants were ground inliers and the 60 % check failed
  // the first recovery; 5 mm still excludes spears. (In a full solve of the lab preset the wider
  // band costs accuracy: height 0.56 -> 2.0 mm, so the first-calibration tests keep 3 mm.)
  options.set_ground_inlier_mm(5);
  options.set_max_plane_residual_mm(3);
  Calibrator calibrator(r.truth, options, TrueCalibration(r.truth));
  double recovered_s = -1;
  size_t recovered_at = 0;
  for (size_t i = 0; i < r.instants.size() && recovered_s < 0; ++i) {
    const Update u = calibrator.AddInstant(r.instants[i]);
    if (r.time_s[i] < knock_s) {
      EXPECT_NE(u.kind, Kind::kRejected) << "before the knock, instant " << i << ": " << u.message;
      EXPECT_EQ(calibrator.recovering(), -1) << "instant " << i;
    }
    if (u.kind == Kind::kAccepted && r.time_s[i] >= knock_s) {
      recovered_s = r.time_s[i];
      recovered_at = i;
      const test::Errors e = test::Compare(calibrator.current(), r.truth, &r.true_T_rig_cam[i]);
      Print("recovered " + std::to_string(recovered_s - knock_s) + " s after the knock", e, u);
      // Measured: 1.12 mm, 0.078 deg; the ground kept from the true calibration, so the normal
      // and height seen by the knocked camera (0.075 deg, 0.95 mm) are its pose's errors.
      EXPECT_LT(e.position_m, 0.002);
      EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
      EXPECT_LT(e.normal_rad, 0.1 * kDeg);
      EXPECT_LT(e.height_m, 0.0012);
    }
  }
  ASSERT_GT(recovered_s, 0) << "no corrected calibration; " << calibrator.diagnostics().last_rejection;
  EXPECT_LE(recovered_s - knock_s, 0.6 + 1e-9);
  // The cameras that were not knocked are untouched.
  EXPECT_TRUE(calibrator.current().cameras[0].T_rig_cam.isApprox(TrueCalibration(r.truth).cameras[0].T_rig_cam));
  EXPECT_TRUE(calibrator.current().cameras[2].T_rig_cam.isApprox(TrueCalibration(r.truth).cameras[2].T_rig_cam));
  EXPECT_EQ(calibrator.recovering(), -1);
  EXPECT_GT(recovered_at, 0u);
}

// Bad inputs over 4 rendered instants (a solve of 4: half the rendering of 8, as CTest runs
// every test in its own process): the solve is rejected with its reason, the true calibration
// (version 1) stays current.
constexpr int kBadInputInstants = 4;
void ExpectKept(test::RenderedOptions ro, const std::string& reason_part) {
  ro.num_instants = kBadInputInstants;
  ro.bayer = true;
  const test::Rendered r = test::RenderInstants(ro);
  config::CalibSolveOptions options = test::RenderedSolveOptions(r.truth);
  options.set_instants_per_solve(kBadInputInstants);
  Calibrator calibrator(r.truth, options, TrueCalibration(r.truth));
  Update last;
  for (const InstantFeatures& i : r.instants) {
    last = calibrator.AddInstant(i);
    EXPECT_NE(last.kind, Kind::kAccepted) << last.message;
  }
  std::printf("%s\n", last.message.c_str());
  ASSERT_EQ(last.kind, Kind::kRejected);
  EXPECT_NE(last.message.find(reason_part), std::string::npos) << last.message;
  EXPECT_NE(last.message.find("calibration kept"), std::string::npos) << last.message;
  EXPECT_EQ(calibrator.current().version, 1u);
  EXPECT_EQ(calibrator.diagnostics().last_rejection, last.message);
  EXPECT_GE(calibrator.diagnostics().rejections, 1);
  const test::Errors e = test::Compare(calibrator.current(), r.truth);
  EXPECT_LT(e.position_m, 1e-9);
}

TEST(SimCalibrationTest, AllFeaturesOnSpearsKeepsCalibration) {
  test::RenderedOptions ro;
  ro.preset = "farm";  // the most objects
  ro.objects_only = true;
  ExpectKept(ro, "only ");
}

TEST(SimCalibrationTest, CameraThatNeverSendsKeepsCalibration) {
  test::RenderedOptions ro;
  ro.silent = {2};
  ExpectKept(ro, "camera 'cam2' sent no features in 4 instants");
}

TEST(SimCalibrationTest, TooFewFeaturesKeepsCalibration) {
  test::RenderedOptions ro;
  ro.max_keypoints = 60;
  ExpectKept(ro, "only ");
}

// Offline intrinsics from the simulator's board sequence (preset `calib`: static rig, a 9 x 6
// inner-corner chessboard of 5 cm squares at a new pose per frame, 0.05-0.3 m above the ground
// and tilted up to 35 deg, so at several distances), one camera, against the rig's true model.
TEST(SimCalibrationTest, IntrinsicsFromTheSimulatorsBoardSequence) {
  sim::SimOptions o = sim::PresetOptions("calib");
  o.rig.width_px = 1024;
  o.rig.height_px = 768;
  o.rig.pixel_format = config::MONO8;
  o.num_frames = kBoardViews;
  o.render.threads = 2;
  const sim::Simulation simulation = sim::MakeSimulation(o);
  const sim::Renderer renderer(simulation.scene, simulation.rig, o.render);
  const int camera = 1;
  std::vector<cv::Mat> images;
  for (const sim::FrameState& f : simulation.frames) images.push_back(renderer.Render(f, camera).raw);
  const Chessboard board{o.render.board->inner_cols, o.render.board->inner_rows, o.render.board->square_m};
  const auto estimate = EstimateIntrinsics(images, board);
  ASSERT_TRUE(estimate.ok()) << estimate.reason();
  const IntrinsicsEstimate& e = estimate.value();
  const CameraModel truth = ToCameraModel(simulation.rig.camera(camera));
  // What matters downstream: where a ray lands in the image, over the whole image.
  double worst_px = 0;
  for (double u = 0; u <= truth.width_px - 1; u += (truth.width_px - 1) / 16.0) {
    for (double v = 0; v <= truth.height_px - 1; v += (truth.height_px - 1) / 12.0) {
      const auto p = e.model.Project(truth.Ray({u, v}));
      ASSERT_TRUE(p);
      worst_px = std::max(worst_px, (*p - Eigen::Vector2d(u, v)).norm());
    }
  }
  std::printf("intrinsics: %d of %zu views, RMS %.3f px; fx %+.3f fy %+.3f cx %+.3f cy %+.3f px; "
              "k1 %+.5f k2 %+.5f p1 %+.6f p2 %+.6f k3 %+.5f; worst pixel %.3f px\n",
              e.views_used, images.size(), e.rms_px, e.model.fx_px - truth.fx_px, e.model.fy_px - truth.fy_px,
              e.model.cx_px - truth.cx_px, e.model.cy_px - truth.cy_px,
              e.model.distortion[0] - truth.distortion[0], e.model.distortion[1] - truth.distortion[1],
              e.model.distortion[2] - truth.distortion[2], e.model.distortion[3] - truth.distortion[3],
              e.model.distortion[4] - truth.distortion[4], worst_px);
  // Measured: 20 of 20 views, RMS 0.064 px; fx -0.46, fy -0.16, cx +0.01, cy +0.79 px; k1 -0.0005,
  // k2 +0.0010, p1 -0.0001, p2 -0.00001 (k3 held at 0); worst pixel 0.84 px over the whole image.
  // The board poses face up under one camera looking down at 50 deg, so cy and the tilt of the
  // views trade off: cy is the largest error.
  EXPECT_EQ(e.views_used, kBoardViews);
  EXPECT_LT(e.rms_px, 0.1);
  EXPECT_NEAR(e.model.fx_px, truth.fx_px, 0.001 * truth.fx_px);
  EXPECT_NEAR(e.model.fy_px, truth.fy_px, 0.001 * truth.fy_px);
  EXPECT_NEAR(e.model.cx_px, truth.cx_px, 0.5);
  EXPECT_NEAR(e.model.cy_px, truth.cy_px, 1.0);
  EXPECT_NEAR(e.model.distortion[0], truth.distortion[0], 0.002);
  EXPECT_NEAR(e.model.distortion[1], truth.distortion[1], 0.003);
  EXPECT_NEAR(e.model.distortion[2], truth.distortion[2], 0.0005);
  EXPECT_NEAR(e.model.distortion[3], truth.distortion[3], 0.0005);
  EXPECT_EQ(e.model.distortion[4], 0.0);
  EXPECT_LT(worst_px, 1.0);
}

}  // namespace
}  // namespace asparagus::calib
