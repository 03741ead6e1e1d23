#include "calib_node/ground_plane.h"

#include <gtest/gtest.h>

#include <random>

namespace asparagus::calib {
namespace {

TEST(GroundPlaneTest, RansacIgnoresSpearsAndFindsTiltedPlane) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.5, 0.5), h(0.03, 0.25);
  std::normal_distribution<double> noise(0, 0.0005);
  const double a = 0.02, b = -0.01, c = -0.6;
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 500; ++i) {
    const double x = u(rng), y = u(rng);
    points.emplace_back(x, y, a * x + b * y + c + noise(rng));
  }
  for (int i = 0; i < 200; ++i) {  // spears: 40% of the points, well above the soil
    const double x = u(rng), y = u(rng);
    points.emplace_back(x, y, a * x + b * y + c + h(rng));
  }
  const auto fit = FitGroundPlane(points, 0.003, 200);
  ASSERT_TRUE(fit.ok()) << fit.reason();
  EXPECT_NEAR(fit.value().plane.a, a, 2e-4);
  EXPECT_NEAR(fit.value().plane.b, b, 2e-4);
  EXPECT_NEAR(fit.value().plane.c, c, 1e-4);
  EXPECT_NEAR(static_cast<double>(fit.value().inliers.size()), 500, 5);
  EXPECT_NEAR(fit.value().residual_rms_m, 0.0005, 0.0001);
}

TEST(GroundPlaneTest, LeastSquaresIsThePseudoInverse) {
  const std::vector<Eigen::Vector3d> points = {{0, 0, 1}, {1, 0, 3}, {0, 1, 0}, {1, 1, 2.1}};
  Eigen::MatrixXd A(4, 3);
  Eigen::VectorXd z(4);
  for (int i = 0; i < 4; ++i) {
    A.row(i) << points[static_cast<size_t>(i)].x(), points[static_cast<size_t>(i)].y(), 1;
    z(i) = points[static_cast<size_t>(i)].z();
  }
  const Eigen::Vector3d x = (A.transpose() * A).inverse() * A.transpose() * z;
  const GroundPlane p = LeastSquaresPlane(points, {0, 1, 2, 3});
  EXPECT_NEAR(p.a, x(0), 1e-12);
  EXPECT_NEAR(p.b, x(1), 1e-12);
  EXPECT_NEAR(p.c, x(2), 1e-12);
}

TEST(GroundPlaneTest, TooFewPointsFails) {
  const auto fit = FitGroundPlane({{0, 0, 0}, {1, 0, 0}}, 0.003, 10);
  ASSERT_FALSE(fit.ok());
  EXPECT_EQ(fit.reason(), "ground plane: 2 points, need at least 3");
}

}  // namespace
}  // namespace asparagus::calib
