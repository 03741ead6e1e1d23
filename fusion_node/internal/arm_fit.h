// One arm's line from its blob's cells: moments, direction with the upright prior, the tip walk
// and the per-arm gates (Segmenter's and WindowLine's building blocks).
#pragma once

#include <Eigen/Core>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion::internal {

// Level-weighted moments of a blob's cells (reduced-tile cells as coordinates).
struct Moments {
  double n = 0;  // binary cell count
  double w = 0, wx = 0, wy = 0, wxx = 0, wxy = 0, wyy = 0;
  double near = 1e300, far = -1e300;
  bool border = false;
  int arm = -1;  // index into the result's arms, -1: dropped

  // One cell (x, y) of level v.
  void Add(double x, double y, double v) {
    n += 1;
    w += v;
    wx += v * x;
    wy += v * y;
    wxx += v * x * x;
    wxy += v * x * y;
    wyy += v * y * y;
  }
  // Level-weighted centroid and covariance (cells); w > 0.
  Eigen::Vector2d Centroid() const { return Eigen::Vector2d(wx / w, wy / w); }
  Eigen::Matrix2d Covariance() const {
    const Eigen::Vector2d c = Centroid();
    Eigen::Matrix2d cov;
    cov(0, 0) = wxx / w - c.x() * c.x();
    cov(0, 1) = cov(1, 0) = wxy / w - c.x() * c.y();
    cov(1, 1) = wyy / w - c.y() * c.y();
    return cov;
  }
};

// A blob's line in reduced-tile cells.
struct Geometry {
  Eigen::Vector2d c;  // centroid, cells
  Eigen::Vector2d axis;
  double sigma_minor_m;
  double fit_length = 0;  // cells along the line its fit saw; 0: the whole blob
};

// Where the reduced tile's cells lie: cell (x, y) has its centre at tile pixel b x + (b - 1) / 2,
// so at origin + (x, y) cell.
struct CellGrid {
  double res = 0;   // tile pixel, m
  double cell = 0;  // reduced cell, m
  Eigen::Vector2d origin, nadir;  // rig frame, m
};
CellGrid CellsOf(const GroundTile& tile, int binning);

inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Similar triangles: the height of an upright spear whose arm is `l` long, its base `d` from the
// nadir of a camera at height `z`.
inline double HeightFromArm(double l, double d, double z) { return l * z / (d + l); }

// Where cell (x, y) lies along the blob's line, from its centroid (cells).
inline double Along(const Geometry& g, double x, double y) {
  return (x - g.c.x()) * g.axis.x() + (y - g.c.y()) * g.axis.y();
}

// Angle between an arm's axis and the ray from its camera's nadir through its centroid.
double RayAngle(const Eigen::Vector2d& axis, const Eigen::Vector2d& centroid, const Eigen::Vector2d& nadir);

// Sets the arm's direction variance (a line fitted to a bar of length L has one in proportion to
// 1 / L^3; line_angle_sigma_rad is that of a mean-length arm) and applies the upright prior.
// Call with the blob's own extents (before the tip walk).
void DirectionWithPrior(const Eigen::Vector2d& nadir, const config::FusionHypotheses& o, double fit_length_m, Arm* a);

// Moves the arm's far end out along its line while the tile's level there stays at or above
// `threshold_fraction` of its working threshold: the head and apex are marked more weakly than the
// stem. Samples every pixel along the line, three pixels across (the apex is narrow) centred on the
// line or anywhere across the arm's mean width (area over length: the head can lie beside a long
// arm's line), bridging gaps up to tip_max_gap_m; returns whether the walk, that band included, ran
// into the tile's edge (the arm is then cut off).
bool FollowTip(const GroundTile& tile, const config::FusionHypotheses& o, double threshold_fraction, Arm* arm);

// An arm's extent and direction are set: walks its tip, then its width, solidity and the per-arm
// gates. The solidity is over the thresholded extent, where its area and `sigma_minor_m` (its
// spread across the line) come from, not the walked tip's; the width over the whole.
void FinishArm(const GroundTile& tile, const config::FusionHypotheses& o, double sigma_minor_m, Arm* arm);

// Refits the blob's line (and its arm's) to the cells of `q`, part of the blob; returns false,
// keeping the whole blob's, when that part is no longer than it is wide (no axis worth the name).
bool RefitLine(const Moments& q, const CellGrid& cells, Geometry* g, Arm* arm);

}  // namespace asparagus::fusion::internal
