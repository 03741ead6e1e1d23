#include "sim/board.h"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "common/rig.h"
#include "sim/sequence.h"

namespace asparagus::sim {
namespace {

TEST(BoardSequence, RenderedCornersAreFoundWhereTheModelProjectsThem) {
  SimOptions o = PresetOptions("calib");
  o.rig.width_px = 960;
  o.rig.height_px = 720;
  o.rig.pixel_format = config::MONO8;
  o.num_frames = 4;
  const Simulation sim = MakeSimulation(o);
  const Renderer renderer(sim.scene, sim.rig, o.render);
  const std::vector<Eigen::Vector3d> corners = BoardCorners(*o.render.board);
  int views = 0, detected = 0;
  for (const FrameState& f : sim.frames) {
    ASSERT_TRUE(f.T_rig_board);
    for (int c = 0; c < sim.rig.camera_size(); ++c) {
      const cv::Mat image = renderer.Render(f, c).raw;
      std::vector<cv::Point2f> found;
      ++views;
      if (!cv::findChessboardCornersSB(image, cv::Size(o.render.board->inner_cols, o.render.board->inner_rows), found,
                                       cv::CALIB_CB_ACCURACY)) {
        continue;  // OpenCV misses some very oblique views
      }
      ++detected;
      const CameraModel model = ToCameraModel(sim.rig.camera(c));
      const Pose3 T_cam_board = (f.T_rig_cam[c]).inverse() * *f.T_rig_board;
      // OpenCV may report the corners in reverse order.
      double err_fwd = 0, err_rev = 0;
      for (size_t i = 0; i < corners.size(); ++i) {
        const Eigen::Vector2d p = *model.Project(T_cam_board * corners[i]);
        const cv::Point2f& a = found[i];
        const cv::Point2f& b = found[corners.size() - 1 - i];
        err_fwd += std::hypot(a.x - p.x(), a.y - p.y());
        err_rev += std::hypot(b.x - p.x(), b.y - p.y());
      }
      EXPECT_LT(std::min(err_fwd, err_rev) / corners.size(), 0.15) << "frame " << f.index << " camera " << c;
    }
  }
  EXPECT_GE(detected, views - 2) << detected << " of " << views << " views detected";
}

}  // namespace
}  // namespace asparagus::sim
