// Robust ground-plane fit (paper section 3.1): z = a x + b y + c by least squares (the left
// pseudo-inverse), inside RANSAC so that spears and clutter standing above the soil do not tilt it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calib_node/calibration.h"

namespace asparagus::calib {

struct PlaneFit {
  GroundPlane plane;            // in the points' frame
  std::vector<int> inliers;     // indices into the points
  double residual_rms_m = 0;    // RMS orthogonal distance of the inliers to the plane
};

// Points in any frame whose z is roughly up (the plane must not be vertical in it).
// `inlier_m`: orthogonal distance under which a point is a ground inlier. Deterministic for a
// given seed. Fails with a reason for fewer than 3 points or no plane with 3 inliers.
Result<PlaneFit> FitGroundPlane(const std::vector<Eigen::Vector3d>& points, double inlier_m,
                                int iterations, uint32_t seed = 1);

// Least-squares z = a x + b y + c through the given points (x = (A^T A)^-1 A^T z).
GroundPlane LeastSquaresPlane(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<int>& subset);

// Orthogonal distance of p to the plane, metres (positive above).
double PlaneDistance(const GroundPlane& plane, const Eigen::Vector3d& p);

}  // namespace asparagus::calib
