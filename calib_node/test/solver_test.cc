#include "calib_node/solver.h"

#include <gtest/gtest.h>

#include "calib_node/test/synthetic.h"
#include "common/rig.h"

namespace asparagus::calib {
namespace {

constexpr double kDeg = M_PI / 180;

SolveProblem FullProblem(const config::Rig& start, const config::Rig& truth) {
  SolveProblem p;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const config::Camera& c : start.camera()) {
    p.cameras.ids.push_back(c.id());
    p.cameras.models.push_back(ToCameraModel(c));
    p.prior_T_rig_cam.push_back(ToPose(c.t_rig_cam()));
    centroid += p.prior_T_rig_cam.back().translation().head<2>();
  }
  p.held.assign(p.cameras.ids.size(), false);
  p.scale_a = 0;
  p.scale_b = 2;
  // The measured baseline: the true one (a tape measure is good to a fraction of a millimetre).
  p.baseline_m = (ToPose(truth.camera(0).t_rig_cam()).translation() -
                  ToPose(truth.camera(2).t_rig_cam()).translation()).norm();
  p.centroid_xy_m = centroid / start.camera_size();
  return p;
}

Calibration ToCalibration(const Solution& s) {
  Calibration c;
  c.cameras = s.cameras;
  c.ground_plane = s.ground_plane;
  c.quality = s.quality;
  return c;
}

TEST(SolverTest, FullSolveFromPerturbedNominalReachesAccuracy) {
  const config::Rig truth = test::TrueRig();
  const config::Rig start = PerturbedRig(truth, 1.5, 0.01, 3);
  test::SceneOptions scene;
  const auto instants = test::MakeInstants(truth, scene);
  const auto solved = Solve(FullProblem(start, truth), instants, test::TestSolveOptions());
  ASSERT_TRUE(solved.ok()) << solved.reason();
  const test::Errors before = test::Compare(NominalCalibration(start), truth);
  const test::Errors e = test::Compare(ToCalibration(solved.value()), truth);
  RecordProperty("position_mm", std::to_string(e.position_m * 1e3));
  std::printf("before: %.2f mm %.3f deg; after: position %.3f mm, rotation %.4f deg, normal %.4f "
              "deg, height %.3f mm; rms %.3f px, plane %.3f mm, %d points (%d ground)\n",
              before.position_m * 1e3, before.rotation_rad / kDeg, e.position_m * 1e3,
              e.rotation_rad / kDeg, e.normal_rad / kDeg, e.height_m * 1e3,
              solved.value().quality.reprojection_rms_px, solved.value().quality.plane_residual_mm,
              solved.value().quality.points_used, solved.value().quality.ground_points);
  EXPECT_LT(e.position_m, 0.002);
  EXPECT_LT(e.rotation_rad, 0.1 * kDeg);
  EXPECT_LT(e.normal_rad, 0.1 * kDeg);
  EXPECT_LT(e.height_m, 0.001);
  EXPECT_LT(solved.value().quality.reprojection_rms_px, 0.6);
}

TEST(SolverTest, TooFewFeaturesFailsWithReason) {
  const config::Rig truth = test::TrueRig();
  test::SceneOptions scene;
  scene.ground_points_per_m = 20;
  scene.spear_points = 0;
  const auto solved = Solve(FullProblem(truth, truth), test::MakeInstants(truth, scene),
                            test::TestSolveOptions());
  ASSERT_FALSE(solved.ok());
  // ~40 ground points over 1.6 m: the coarse pass already has too few at any one instant.
  EXPECT_NE(solved.reason().find("triangulated points at the best-seen instant (need 20)"), std::string::npos)
      << solved.reason();
}

}  // namespace
}  // namespace asparagus::calib
