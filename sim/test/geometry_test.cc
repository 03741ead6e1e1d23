// The renderer against the camera model: where a spear's axis, base and apex land in the image,
// and the paper's chicken foot (three arms meeting at the base) after ground projection.
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

#include "common/rig.h"
#include "sim/motion.h"
#include "sim/render.h"
#include "sim/rig.h"
#include "sim/test/test_util.h"

namespace asparagus::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// Coverage splatted from each pixel as 8x8 sub-points, in coordinates (along, across) relative to
// an image point and direction.
struct Splat {
  double along, across, weight;
};
std::vector<Splat> SplatAround(const cv::Mat& coverage, const Vector2d& origin, const Vector2d& dir, double radius) {
  const Vector2d normal(-dir.y(), dir.x());
  std::vector<Splat> out;
  for (int v = std::max(0, static_cast<int>(origin.y() - radius)); v <= std::min(coverage.rows - 1, static_cast<int>(origin.y() + radius)); ++v) {
    for (int u = std::max(0, static_cast<int>(origin.x() - radius)); u <= std::min(coverage.cols - 1, static_cast<int>(origin.x() + radius)); ++u) {
      const double c = coverage.at<uint8_t>(v, u) / 255.0;
      if (c == 0) continue;
      for (int j = 0; j < 8; ++j) {
        for (int i = 0; i < 8; ++i) {
          const Vector2d p = Vector2d(u + (i + 0.5) / 8 - 0.5, v + (j + 0.5) / 8 - 0.5) - origin;
          out.push_back({p.dot(dir), p.dot(normal), c / 64});
        }
      }
    }
  }
  return out;
}

// Width profile: coverage per unit length along `dir`, in bins of `bin` px.
std::vector<double> Profile(const std::vector<Splat>& splats, double from, double to, double bin, double max_across) {
  std::vector<double> w(static_cast<size_t>(std::ceil((to - from) / bin)), 0);
  for (const Splat& s : splats) {
    if (s.along < from || s.along >= to || std::abs(s.across) > max_across) continue;
    w[static_cast<size_t>((s.along - from) / bin)] += s.weight / bin;
  }
  return w;
}

struct SingleSpear {
  config::Rig rig;
  FrameState frame;
  CameraImage image;
  CameraModel model;
  Pose3 T_cam_field;
};

SingleSpear RenderOne(const Renderer& renderer, const config::Rig& rig, int camera) {
  SingleSpear s;
  s.rig = rig;
  s.frame = MakeFrames(s.rig, MotionOptions{}, 1, 1)[0];
  s.image = renderer.Render(s.frame, camera);
  s.model = ToCameraModel(s.rig.camera(camera));
  s.T_cam_field = (s.frame.T_field_rig * s.frame.T_rig_cam[camera]).inverse();
  return s;
}

TEST(Geometry, SpearAxisBaseAndApexLandWhereTheCameraModelPutsThem) {
  const Vector3d base(0.06, 0.04, 0);
  const double length = 0.30, diameter = 0.02;
  const Scene scene = testing::OneSpear(base, length, diameter);
  const config::Rig rig = DefaultRig(testing::SmallRig(1280, 960));
  const Renderer renderer(scene, rig, testing::CoverageOptions(8));
  for (int camera = 0; camera < 3; ++camera) {
    SCOPED_TRACE("camera " + std::to_string(camera));
    const SingleSpear s = RenderOne(renderer, rig, camera);
    auto project = [&](const Vector3d& p) { return *s.model.Project(s.T_cam_field * p); };
    const Vector3d up(0, 0, 1);

    // Axis: the coverage centroid across the spear at several heights (constant radius there,
    // so symmetric about the projected axis).
    for (double z : {0.04, 0.08, 0.12}) {
      const Vector2d p = project(base + z * up);
      const Vector2d dir = (project(base + (z + 0.002) * up) - project(base + (z - 0.002) * up)).normalized();
      double sum = 0, moment = 0;
      for (const Splat& sp : SplatAround(s.image.raw, p, dir, 30)) {
        if (std::abs(sp.along) > 3) continue;
        sum += sp.weight;
        moment += sp.weight * sp.across;
      }
      ASSERT_GT(sum, 0);
      EXPECT_LT(std::abs(moment / sum), 0.05) << "axis at z " << z;
    }

    // Apex: the projected width of the apex cone falls linearly to zero at the apex.
    const Vector3d tip = scene.objects[0].tip_field;
    const Primitive& cone = scene.objects[0].primitives.back();
    const Vector2d pt = project(tip);
    const Vector2d tdir = (pt - project(cone.p0_field)).normalized();
    const double cone_px = (pt - project(cone.p0_field)).norm();
    ASSERT_GT(cone_px, 5);
    const double bin = 0.25;
    const std::vector<Splat> near_tip = SplatAround(s.image.raw, pt, tdir, cone_px + 25);
    const std::vector<double> w = Profile(near_tip, -cone_px, 0, bin, 20);
    double sa = 0, sw = 0, saa = 0, saw = 0;
    int n = 0;
    for (size_t i = 0; i < w.size(); ++i) {
      const double a = -cone_px + (i + 0.5) * bin;
      if (a < -0.8 * cone_px || a > -0.25 * cone_px) continue;
      sa += a;
      sw += w[i];
      saa += a * a;
      saw += a * w[i];
      ++n;
    }
    const double slope = (n * saw - sa * sw) / (n * saa - sa * sa), offset = (sw - slope * sa) / n;
    EXPECT_LT(slope, 0);
    EXPECT_LT(std::abs(-offset / slope), 0.25) << "apex off by " << -offset / slope << " px";

    // Base: the stem ends in the near half of its ground circle, a half-ellipse in the image
    // whose profile crosses half the stem width at 0.866 of its depth beyond the base point.
    const Vector2d pb = project(base);
    const Vector2d bdir = (pb - project(base + 0.01 * up)).normalized();  // away from the stem
    double depth = 0;
    for (int k = 0; k < 360; ++k) {
      const double th = k * M_PI / 180;
      const Vector2d q = project(base + 0.5 * diameter * Vector3d(std::cos(th), std::sin(th), 0));
      depth = std::max(depth, (q - pb).dot(bdir));
    }
    const std::vector<Splat> near_base = SplatAround(s.image.raw, pb, bdir, 40);
    const std::vector<double> wb = Profile(near_base, -10, depth + 5, bin, 25);
    double stem_width = 0;
    int stem_bins = 0;
    for (size_t i = 0; i < wb.size(); ++i) {
      const double a = -10 + (i + 0.5) * bin;
      if (a < -8 || a > -4) continue;
      stem_width += wb[i];
      ++stem_bins;
    }
    stem_width /= stem_bins;
    double crossing = NAN;
    for (size_t i = 1; i < wb.size(); ++i) {
      if (wb[i - 1] >= 0.5 * stem_width && wb[i] < 0.5 * stem_width) {
        const double a0 = -10 + (i - 0.5) * bin;
        crossing = a0 + bin * (wb[i - 1] - 0.5 * stem_width) / (wb[i - 1] - wb[i]);
      }
    }
    ASSERT_FALSE(std::isnan(crossing));
    // (The half-ellipse model is exact only when the stem is seen perpendicular to an ellipse axis.)
    EXPECT_NEAR(crossing, 0.866 * depth, 0.5) << "base half-width crossing, ellipse depth " << depth;
  }
}

TEST(Geometry, VerticalSpearFromThreeCamerasGivesThreeArmsMeetingAtItsBase) {
  const Vector2d base(0.03, -0.02);
  const Scene scene = testing::OneSpear({base.x(), base.y(), 0}, 0.22, 0.015);
  const config::Rig rig = DefaultRig(testing::SmallRig(640, 480));
  const FrameState frame = MakeFrames(rig, MotionOptions{}, 1, 1)[0];
  const Renderer renderer(scene, rig, testing::CoverageOptions(1));
  const GroundGrid grid = ToGroundGrid(rig.ground_region());
  struct Line {
    Vector2d point, dir;
  };
  std::vector<Line> arms;
  for (int c = 0; c < 3; ++c) {
    const CameraImage image = renderer.Render(frame, c);
    const CameraModel model = ToCameraModel(rig.camera(c));
    const Pose3 T_rig_cam = ToPose(rig.camera(c).t_rig_cam());
    cv::Mat K, dist, map1, map2, undistorted, ground;
    cv::eigen2cv(model.K(), K);
    dist = cv::Mat(1, 5, CV_64F, const_cast<double*>(model.distortion.data())).clone();
    cv::initUndistortRectifyMap(K, dist, cv::Mat(), K, image.labels.size(), CV_32FC1, map1, map2);
    cv::remap(image.labels, undistorted, map1, map2, cv::INTER_NEAREST);
    const Eigen::Matrix3d M = GroundToImageHomography(model.K(), T_rig_cam) * grid.PixelToGround();
    cv::Mat Mcv;
    cv::eigen2cv(M, Mcv);
    cv::warpPerspective(undistorted, ground, Mcv, cv::Size(grid.width_px, grid.height_px),
                        cv::INTER_NEAREST | cv::WARP_INVERSE_MAP);
    // The arm: principal axis of the spear's ground pixels.
    std::vector<Vector2d> pts;
    for (int v = 0; v < ground.rows; ++v) {
      for (int u = 0; u < ground.cols; ++u) {
        if (ground.at<uint16_t>(v, u) == 1) pts.push_back(grid.ToGround(Vector2d(u, v)));
      }
    }
    ASSERT_GT(pts.size(), 500u) << "camera " << c;
    Vector2d mean = Vector2d::Zero();
    for (const Vector2d& p : pts) mean += p;
    mean /= pts.size();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const Vector2d& p : pts) cov += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Vector2d dir = eig.eigenvectors().col(1);
    // Long and thin, and pointing away from the camera's nadir.
    EXPECT_GT(eig.eigenvalues()(1), 20 * eig.eigenvalues()(0));
    const Vector2d nadir = T_rig_cam.translation().head<2>();
    EXPECT_GT((mean - base).dot(base - nadir), 0) << "camera " << c;
    EXPECT_GT(std::abs(dir.dot((base - nadir).normalized())), 0.999) << "camera " << c;
    arms.push_back({mean, dir});
  }
  for (int i = 0; i < 3; ++i) {
    const Line& a = arms[i];
    const Line& b = arms[(i + 1) % 3];
    Eigen::Matrix2d A;
    A << a.dir, -b.dir;
    const Eigen::Vector2d st = A.colPivHouseholderQr().solve(b.point - a.point);
    const Vector2d meet = a.point + st(0) * a.dir;
    EXPECT_LT((meet - base).norm(), 0.002) << "arms " << i << " and " << (i + 1) % 3 << " meet at "
                                           << meet.transpose() << ", base " << base.transpose();
  }
}

}  // namespace
}  // namespace asparagus::sim
