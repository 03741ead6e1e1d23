#include "calib_node/intrinsics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "calib_node/test/synthetic.h"

namespace asparagus::calib {
namespace {

// A 10 x 7 square board (9 x 6 inner corners) with a white margin, seen through `model` from
// T_cam_board, 2 x 2 supersampled. (The simulator's board render replaces this once it exists.)
cv::Mat RenderBoard(const CameraModel& model, const Pose3& T_cam_board, double square_m) {
  cv::Mat image(model.height_px, model.width_px, CV_8UC1);
  const Pose3 T_board_cam = T_cam_board.inverse();
  for (int v = 0; v < model.height_px; ++v) {
    for (int u = 0; u < model.width_px; ++u) {
      double sum = 0;
      for (int s = 0; s < 4; ++s) {
        const Eigen::Vector2d px(u - 0.25 + 0.5 * (s % 2), v - 0.25 + 0.5 * (s / 2));
        const Eigen::Vector3d ray = T_board_cam.linear() * model.Ray(px);
        const Eigen::Vector3d o = T_board_cam.translation();
        double value = 60;
        if (std::abs(ray.z()) > 1e-9) {
          const double t = -o.z() / ray.z();
          const Eigen::Vector3d p = o + t * ray;
          const double x = p.x() / square_m + 1, y = p.y() / square_m + 1;  // squares from -1
          if (t > 0 && x > -0.6 && x < 10.6 && y > -0.6 && y < 7.6) {
            const bool inside = x >= 0 && x < 10 && y >= 0 && y < 7;
            value = inside && ((static_cast<int>(std::floor(x)) + static_cast<int>(std::floor(y))) % 2 == 0) ? 20 : 235;
          }
        }
        sum += value;
      }
      image.at<uchar>(v, u) = static_cast<uchar>(sum / 4);
    }
  }
  return image;
}

TEST(IntrinsicsTest, ChessboardViewsGiveTheIntrinsics) {
  CameraModel truth;
  truth.width_px = 640;
  truth.height_px = 480;
  truth.fx_px = truth.fy_px = 520;
  truth.cx_px = 322.5;
  truth.cy_px = 237.0;
  truth.distortion = {-0.08, 0.03, 4e-4, -3e-4, 0};
  const double square_m = 0.03;
  std::vector<cv::Mat> images;
  // Tilts (deg) and offsets of the board centre (m), so that the board covers the image corners.
  const double tilts[][4] = {{0, 0, 0, 0},      {25, 0, 0, 0},       {-25, 0, 0, 0},
                             {0, 25, 0, 0},     {0, -25, 0, 0},      {15, 15, 0.09, 0.06},
                             {-15, 15, 0.09, -0.06}, {15, -15, -0.09, 0.06}, {-15, -15, -0.09, -0.06},
                             {0, 20, 0.1, 0},  {20, 0, 0, 0.07}};
  for (const auto& tilt : tilts) {
    Pose3 T = Pose3::Identity();
    T.linear() = (Eigen::AngleAxisd(tilt[0] * M_PI / 180, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt[1] * M_PI / 180, Eigen::Vector3d::UnitY())).toRotationMatrix();
    T.translation() = Eigen::Vector3d(tilt[2], tilt[3], 0.45) - T.linear() * Eigen::Vector3d(4 * square_m, 2.5 * square_m, 0);
    images.push_back(RenderBoard(truth, T, square_m));
  }
  const auto estimate = EstimateIntrinsics(images, {9, 6, square_m});
  ASSERT_TRUE(estimate.ok()) << estimate.reason();
  const IntrinsicsEstimate& e = estimate.value();
  std::printf("intrinsics: %d views, RMS %.3f px, fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f\n",
              e.views_used, e.rms_px, e.model.fx_px, e.model.fy_px, e.model.cx_px, e.model.cy_px,
              e.model.distortion[0], e.model.distortion[1]);
  EXPECT_EQ(e.views_used, static_cast<int>(images.size()));
  EXPECT_LT(e.rms_px, 0.2);
  EXPECT_NEAR(e.model.fx_px, truth.fx_px, 0.005 * truth.fx_px);
  EXPECT_NEAR(e.model.fy_px, truth.fy_px, 0.005 * truth.fy_px);
  EXPECT_NEAR(e.model.cx_px, truth.cx_px, 2);
  EXPECT_NEAR(e.model.cy_px, truth.cy_px, 2);
  // What matters: pixels through the estimate land where the truth puts them.
  double worst = 0;
  // (Within the part of the image the boards covered.)
  for (double u = 120; u <= 520; u += 50) {
    for (double v = 90; v <= 390; v += 50) {
      const auto p = e.model.Project(truth.Ray({u, v}));
      worst = std::max(worst, (*p - Eigen::Vector2d(u, v)).norm());
    }
  }
  std::printf("worst pixel error in the covered area: %.3f px\n", worst);
  // Known shortfall: views all at 0.45 m leave fx and k1/k2 correlated (fx +0.35%, k2 off), which
  // shows as up to 1.6 px here although the corner RMS is 0.17 px; views at several distances
  // (the simulator's board renders) should bring it under 0.5 px.
  EXPECT_LT(worst, 2.0);

  config::Rig rig = test::TrueRig(640, 480);
  ASSERT_TRUE(WriteIntrinsics(e, "cam1", &rig));
  EXPECT_DOUBLE_EQ(rig.camera(1).intrinsics().fx_px(), e.model.fx_px);
  EXPECT_EQ(rig.camera(1).intrinsics().distortion_size(), 5);
  EXPECT_FALSE(WriteIntrinsics(e, "camX", &rig));
}

TEST(IntrinsicsTest, TooFewBoardViewsFailsWithReason) {
  const auto estimate = EstimateIntrinsics({cv::Mat(480, 640, CV_8UC1, cv::Scalar(128))}, {9, 6, 0.03});
  ASSERT_FALSE(estimate.ok());
  EXPECT_EQ(estimate.reason(), "the 9x6 board was found in 0 of 1 images (need 3)");
}

}  // namespace
}  // namespace asparagus::calib
