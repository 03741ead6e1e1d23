#include "sim/rig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/config.h"
#include "common/rig.h"

namespace asparagus::sim {
namespace {

TEST(DefaultRig, PassesTheRigChecks) {
  const config::Rig rig = DefaultRig();
  ConfigProblems problems("DefaultRig", rig);
  CheckRig(rig, problems);
  EXPECT_TRUE(problems.empty()) << problems.Report();
  ASSERT_EQ(rig.camera_size(), 3);
  EXPECT_EQ(rig.camera(0).id(), "cam0");
  EXPECT_EQ(rig.camera(0).width_px(), 2048u);
  EXPECT_EQ(rig.camera(0).height_px(), 1536u);
  EXPECT_EQ(rig.camera(0).pixel_format(), config::BAYER_RG8);
  EXPECT_DOUBLE_EQ(rig.trigger_rate_hz(), 55);
  EXPECT_DOUBLE_EQ(rig.harvest_window().min_height_m(), 0.20);
  EXPECT_DOUBLE_EQ(rig.harvest_window().max_height_m(), 0.25);
  const GroundGrid grid = ToGroundGrid(rig.ground_region());
  EXPECT_EQ(grid.width_px, 1000);
  EXPECT_EQ(grid.height_px, 800);
}

TEST(DefaultRig, CamerasOnAnArcSixtyDegreesApartAt0_6m) {
  const config::Rig rig = DefaultRig();
  std::vector<double> azimuths;
  for (const config::Camera& cam : rig.camera()) {
    const Pose3 T = ToPose(cam.t_rig_cam());
    EXPECT_NEAR(T.translation().z(), 0.6, 1e-12);
    EXPECT_NEAR(T.translation().head<2>().norm(), 0.45, 1e-12);
    // The optical axis passes through the rig origin.
    const Eigen::Vector3d axis = T.linear().col(2);
    const double t = -T.translation().z() / axis.z();
    EXPECT_LT((T.translation() + t * axis).norm(), 1e-9);
    azimuths.push_back(std::atan2(axis.y(), axis.x()) * 180 / M_PI);
  }
  EXPECT_NEAR(std::remainder(azimuths[1] - azimuths[0], 360), 60, 1e-9);
  EXPECT_NEAR(std::remainder(azimuths[2] - azimuths[1], 360), 60, 1e-9);
}

// Eight cameras at the default 60 deg step would take 420 deg: cam6 stood on cam0 and cam7 on cam1.
// They share the circle instead, 45 deg apart from -247.5 deg (the arc still centred on -90 deg),
// each looking at the origin; six (360 deg) keep the 60 deg step.
TEST(DefaultRig, MoreCamerasThanTheArcHoldsShareTheCircle) {
  RigOptions o;
  o.num_cameras = 8;
  o.width_px = 640;
  o.height_px = 480;
  const config::Rig rig = DefaultRig(o);
  ASSERT_EQ(rig.camera_size(), 8);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p = ToPose(rig.camera(i).t_rig_cam()).translation();
    const double az = (-247.5 + 45 * i) * M_PI / 180;
    EXPECT_NEAR((p - Eigen::Vector3d(0.45 * std::cos(az), 0.45 * std::sin(az), 0.6)).norm(), 0, 1e-12) << i;
    for (int j = 0; j < i; ++j) {
      // Neighbours on a 0.45 m circle 45 deg apart: 2 * 0.45 * sin(22.5 deg) = 0.344 m.
      EXPECT_GT((p - ToPose(rig.camera(j).t_rig_cam()).translation()).norm(), 0.344) << i << " " << j;
    }
  }
  o.num_cameras = 6;
  const config::Rig six = DefaultRig(o);
  for (int i = 0; i < 6; ++i) {
    const double az = (-240 + 60 * i) * M_PI / 180;
    const Eigen::Vector3d p = ToPose(six.camera(i).t_rig_cam()).translation();
    EXPECT_NEAR((p - Eigen::Vector3d(0.45 * std::cos(az), 0.45 * std::sin(az), 0.6)).norm(), 0, 1e-12) << i;
  }
}

// Every camera sees the central 60% of the region (of each side), most of the region is seen by all
// three, and every point of it by at least one.
TEST(DefaultRig, CamerasCoverTheGroundRegion) {
  for (int width : {640, 2048}) {
    RigOptions o;
    o.width_px = width;
    o.height_px = width * 3 / 4;
    const config::Rig rig = DefaultRig(o);
    const config::GroundRegion& g = rig.ground_region();
    int seen_by_all = 0, total = 0, min_seen = 3;
    for (double x = g.x_min_m(); x <= g.x_max_m() + 1e-9; x += 0.02) {
      for (double y = g.y_min_m(); y <= g.y_max_m() + 1e-9; y += 0.02) {
        int seen = 0;
        for (const config::Camera& cam : rig.camera()) {
          const auto px = ToCameraModel(cam).Project(ToPose(cam.t_rig_cam()).inverse() * Eigen::Vector3d(x, y, 0));
          seen += px && ToCameraModel(cam).InImage(*px);
        }
        const bool central = std::abs(x) <= 0.3 * (g.x_max_m() - g.x_min_m()) + 1e-9 &&
                             std::abs(y) <= 0.3 * (g.y_max_m() - g.y_min_m()) + 1e-9;
        if (central) {
          EXPECT_EQ(seen, 3) << x << "," << y;
        }
        seen_by_all += seen == 3;
        min_seen = std::min(min_seen, seen);
        ++total;
      }
    }
    EXPECT_GE(min_seen, 1);
    EXPECT_GT(static_cast<double>(seen_by_all) / total, 0.7);
    RecordProperty("seen_by_all_" + std::to_string(width), std::to_string(static_cast<double>(seen_by_all) / total));
    std::printf("width %d: %.0f%% of the region seen by all cameras, every point by >= %d\n", width,
                100.0 * seen_by_all / total, min_seen);
    // A machine-vision lens, not a fisheye.
    const double hfov_deg = 2 * std::atan(0.5 * width / rig.camera(0).intrinsics().fx_px()) * 180 / M_PI;
    EXPECT_LT(hfov_deg, 95);
  }
}

TEST(DefaultRig, RejectsBadOptionsNamingThem) {
  RigOptions o;
  o.num_cameras = 0;
  try {
    DefaultRig(o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("num_cameras"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace asparagus::sim
