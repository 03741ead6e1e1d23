#include "fusion_node/internal/segment.h"

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace asparagus::fusion::internal {

namespace {

using Run = Segmenter::Run;

int Root(std::vector<Run>& runs, int i) {
  while (runs[i].parent != i) {
    runs[i].parent = runs[runs[i].parent].parent;
    i = runs[i].parent;
  }
  return i;
}

// A blob cut off by the edge of sight ends in a slanted cut, which pulls its centroid sideways
// and turns its axis: refits each such blob's line to the part before the cut (where the bar is
// whole), so a spear near the region's edge keeps an unbiased arm. Cells are the reduced tile's;
// `seen` says which the camera sees; `root[i]` is run i's blob.
void RefitCutArms(const std::vector<Run>& runs, const std::vector<int>& root, const cv::Mat& small,
                  const SeenCells& seen, const CellGrid& cells, const std::vector<Moments>& m,
                  std::vector<Geometry>* geo, std::vector<Arm>& arms) {
  const int n = static_cast<int>(runs.size());
  std::vector<double> far_cut(n, 1e300), near_cut(n, -1e300);
  std::vector<char> refit(n, 0);
  auto cut_at = [&](int l, double s) {
    if (s > 0) far_cut[l] = std::min(far_cut[l], s);
    else near_cut[l] = std::max(near_cut[l], s);
  };
  for (int i = 0; i < n; ++i) {
    const int l = root[i];
    if (m[l].arm < 0 || !m[l].border) continue;
    refit[l] = 1;
    const Run& r = runs[i];
    const Geometry& g = (*geo)[l];
    const double s0 = Along(g, r.x0, r.y), s1 = Along(g, r.x1 - 1, r.y);
    if (seen.CutAcross(r.y, r.x0, r.x1)) {
      cut_at(l, s0);
      cut_at(l, s1);
    }
    if (seen.CutLeft(r.y, r.x0)) cut_at(l, s0);
    if (seen.CutRight(r.y, r.x1)) cut_at(l, s1);
  }
  std::vector<Moments> kept(n);
  for (int i = 0; i < n; ++i) {
    const int l = root[i];
    if (!refit[l]) continue;
    const Run& r = runs[i];
    const Geometry& g = (*geo)[l];
    // Keep a cell clear of the cut on either side.
    const double lo = near_cut[l] + 1, hi = far_cut[l] - 1;
    const double dy = (r.y - g.c.y()) * g.axis.y();
    double x0 = r.x0, x1 = r.x1 - 1;
    if (std::abs(g.axis.x()) > 1e-9) {
      const double a = g.c.x() + (lo - dy) / g.axis.x(), b = g.c.x() + (hi - dy) / g.axis.x();
      x0 = std::max(x0, std::ceil(std::min(a, b)));
      x1 = std::min(x1, std::floor(std::max(a, b)));
    } else if (dy < lo || dy > hi) {
      continue;
    }
    if (x0 > x1) continue;  // (also keeps huge bounds out of the int casts)
    Moments& q = kept[l];
    const uint8_t* row = small.ptr<uint8_t>(r.y);
    for (int x = static_cast<int>(x0); x <= static_cast<int>(x1); ++x) {
      q.Add(x, r.y, row[x]);
    }
  }
  for (int l = 0; l < n; ++l) {
    const Moments& q = kept[l];
    if (!refit[l] || q.w <= 0 || q.n < 0.25 * m[l].n) continue;
    RefitLine(q, cells, &(*geo)[l], &arms[m[l].arm]);
  }
}

// Refits the line of a blob holding two arms end to end (near_part_length_m)
// to its near part, the nearer arm's alone; a short fit, whose direction leans on the upright
// prior (Geometry::fit_length).
void RefitMergedNearEnds(const std::vector<Run>& runs, const std::vector<int>& root, const cv::Mat& small,
                         const CellGrid& cells, const config::FusionHypotheses& o, const std::vector<Moments>& m,
                         std::vector<Geometry>* geo, std::vector<Arm>& arms) {
  const double cell = cells.cell;
  const int n = static_cast<int>(runs.size());
  std::vector<double> s_min(n, 1e300), s_max(n, -1e300);
  for (int i = 0; i < n; ++i) {
    const int l = root[i];
    if (m[l].arm < 0) continue;
    const Run& r = runs[i];
    const Geometry& g = (*geo)[l];
    for (int x : {r.x0, r.x1 - 1}) {
      const double s = Along(g, x, r.y);
      s_min[l] = std::min(s_min[l], s);
      s_max[l] = std::max(s_max[l], s);
    }
  }
  const double part = o.near_part_length_m() / cell;
  std::vector<Moments> near(n);
  for (int i = 0; i < n; ++i) {
    const int l = root[i];
    if (m[l].arm < 0 || s_max[l] - s_min[l] < 3 * part) continue;
    const Run& r = runs[i];
    const Geometry& g = (*geo)[l];
    const uint8_t* row = small.ptr<uint8_t>(r.y);
    Moments& q = near[l];
    for (int x = r.x0; x < r.x1; ++x) {
      if (Along(g, x, r.y) > s_min[l] + part) continue;
      q.Add(x, r.y, row[x]);
    }
  }
  for (int l = 0; l < n; ++l) {
    const Moments& q = near[l];
    if (q.w <= 0 || q.n < 8) continue;
    Geometry& g = (*geo)[l];
    const Eigen::Vector2d d = q.Centroid() - g.c;
    if (std::abs(g.axis.x() * d.y() - g.axis.y() * d.x()) * cell <= o.near_part_max_offset_m()) continue;
    Arm& arm = arms[m[l].arm];
    if (!RefitLine(q, cells, &g, &arm)) continue;
    g.fit_length = part;
    arm.end_merged = true;
  }
}

// A solid bar cut along its own line gives halves spreading 0.50 of it; the wedge of a spear's
// arm and cell rounding give up to 0.53 (measured on the ray scene's and the simulator's arms).
constexpr double kSolidBarHalvesMaxRatio = 0.535;

// Weighted sums of one line's cells (Split's k-lines).
struct LineFit {
  double n = 0, w = 0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
};

}  // namespace

Segmenter::Segmenter(const config::FusionHypotheses& o, double region_resolution_m_per_px)
    : o_(o), binning_(static_cast<int>(o.binning())) {
  // Gaps up to the closing diameter are bridged when linking runs (a closing's effect on
  // connectivity, without its cost).
  gap_cells_ = static_cast<int>(std::floor(o.closing_diameter_m() / (region_resolution_m_per_px * binning_) + 1e-9));
}

void Segmenter::Segment(const GroundTile& tile, int camera, std::vector<Arm>& arms) {
  SeenCells& seen = seen_[tile.camera_id];
  seen.Set(tile.footprint, tile.grid, binning_);
  if (!Reduce(tile.probability)) return;
  FindRuns(tile.working_threshold);
  if (runs_.empty()) return;
  JoinRuns();
  std::vector<Moments> m = SumMoments(seen);
  const CellGrid cells = CellsOf(tile, binning_);
  const int n = static_cast<int>(runs_.size());
  std::vector<Geometry> geo(n);
  if (!ArmsFromBlobs(tile, camera, cells, m, &geo, arms)) return;
  root_.resize(n);
  for (int i = 0; i < n; ++i) root_[i] = Root(runs_, i);
  const std::vector<Geometry> own = o_.split_min_width_m() > 0 ? geo : std::vector<Geometry>();
  RefitCutArms(runs_, root_, small_, seen, cells, m, &geo, arms);
  if (o_.near_part_length_m() > 0) RefitMergedNearEnds(runs_, root_, small_, cells, o_, m, &geo, arms);
  SetExtents(geo, &m);
  for (int l = 0; l < n; ++l) {
    if (m[l].arm < 0) continue;
    Arm& arm = arms[m[l].arm];
    // The extremes are cell centres: the blob reaches half a cell further.
    arm.near_m = (m[l].near - 0.5) * cells.cell;
    arm.far_m = (m[l].far + 0.5) * cells.cell;
    DirectionWithPrior(cells.nadir, o_, geo[l].fit_length * cells.cell, &arm);
    arm.truncated = m[l].border;
    FinishArm(tile, o_, geo[l].sigma_minor_m, &arm);
  }
  if (o_.split_min_width_m() > 0) SplitWideBlobs(tile, seen, m, own, arms);
}

// The tile reduced by `binning` (area mean) into small_; false when smaller than one cell.
bool Segmenter::Reduce(const cv::Mat& p) {
  const int b = binning_;
  sw_ = p.cols / b, sh_ = p.rows / b;
  if (sw_ < 1 || sh_ < 1) return false;
  if (b > 1) {
    cv::resize(p(cv::Rect(0, 0, sw_ * b, sh_ * b)), small_, cv::Size(sw_, sh_), 0, 0, cv::INTER_AREA);
  } else {
    small_ = p;
  }
  return true;
}

// Runs of cells at or above `level`, gaps within a row bridged; the tile is mostly empty, so look
// 16 cells at a time for the next run's start.
void Segmenter::FindRuns(uint8_t level) {
  const int sw = sw_, sh = sh_;
  const cv::v_uint8x16 at_level = cv::v_setall_u8(level);
  const int gap = gap_cells_;
  runs_.clear();
  row_start_.assign(sh + 1, 0);
  for (int y = 0; y < sh; ++y) {
    row_start_[y] = static_cast<int>(runs_.size());
    const uint8_t* row = small_.ptr<uint8_t>(y);
    int x = 0;
    while (x < sw) {
      if (x + 16 <= sw) {
        const cv::v_uint8x16 hit = cv::v_load(row + x) >= at_level;
        if (!cv::v_check_any(hit)) {
          x += 16;
          continue;
        }
        x += cv::v_scan_forward(hit);
      } else if (row[x] < level) {
        ++x;
        continue;
      }
      const int x0 = x;
      while (x < sw && row[x] >= level) ++x;
      const int id = static_cast<int>(runs_.size());
      if (id > row_start_[y] && x0 - runs_.back().x1 <= gap) {
        runs_.back().x1 = x;  // bridge a small gap within the row
      } else {
        runs_.push_back({y, x0, x, id});
      }
    }
  }
  row_start_[sh] = static_cast<int>(runs_.size());
}

// 8-connected (plus bridged gaps) union of runs with the rows above.
void Segmenter::JoinRuns() {
  const int gap = gap_cells_;
  for (int y = 1; y < sh_; ++y) {
    for (int i = row_start_[y]; i < row_start_[y + 1]; ++i) {
      for (int yy = std::max(0, y - 1 - gap); yy < y; ++yy) {
        for (int j = row_start_[yy]; j < row_start_[yy + 1]; ++j) {
          if (runs_[j].x0 > runs_[i].x1 + gap) break;
          if (runs_[j].x1 + gap < runs_[i].x0) continue;
          const int ri = Root(runs_, i), rj = Root(runs_, j);
          if (ri != rj) runs_[std::max(ri, rj)].parent = std::min(ri, rj);
        }
      }
    }
  }
}

// Each blob's moments, at its root run's index; and whether it touches a cell not seen whole.
std::vector<Moments> Segmenter::SumMoments(const SeenCells& seen) {
  const int n = static_cast<int>(runs_.size());
  std::vector<Moments> m(n);
  for (int i = 0; i < n; ++i) {
    const Run& r = runs_[i];
    Moments& q = m[Root(runs_, i)];
    const uint8_t* row = small_.ptr<uint8_t>(r.y);
    double w = 0, wx = 0, wxx = 0;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = row[x];
      w += v;
      wx += v * x;
      wxx += v * x * x;
    }
    q.n += r.x1 - r.x0;
    q.w += w;
    q.wx += wx;
    q.wxx += wxx;
    q.wy += w * r.y;
    q.wxy += wx * r.y;
    q.wyy += w * r.y * r.y;
    q.border = q.border || seen.Cut(r.y, r.x0, r.x1);
  }
  return m;
}

// An arm per blob of at least min_arm_area_m2: its line by PCA, pointing away from the nadir;
// false when there is none.
bool Segmenter::ArmsFromBlobs(const GroundTile& tile, int camera, const CellGrid& cells, std::vector<Moments>& m,
                              std::vector<Geometry>* geo, std::vector<Arm>& arms) const {
  const double cell = cells.cell;
  const double min_cells = o_.min_arm_area_m2() / (cell * cell);
  bool any = false;
  for (int l = 0; l < static_cast<int>(m.size()); ++l) {
    Moments& q = m[l];
    if (runs_[l].parent != l || q.n < min_cells || q.w <= 0) continue;
    const Eigen::Vector2d c = q.Centroid();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q.Covariance());
    const double l_major = std::max(eig.eigenvalues()(1), 1e-12);
    const double l_minor = std::clamp(eig.eigenvalues()(0), 0.0, l_major);
    Eigen::Vector2d axis = eig.eigenvectors().col(1);
    const Eigen::Vector2d c_m = cells.origin + c * cell;
    if (axis.dot(c_m - cells.nadir) < 0) axis = -axis;
    Arm arm;
    arm.camera = camera;
    arm.camera_rig = tile.camera_position_rig;
    arm.area_m2 = q.n * cell * cell;
    arm.centroid_m = c_m;
    arm.axis = axis;
    arm.orientation_rad = std::atan2(axis.y(), axis.x());
    arm.eccentricity = std::sqrt(1.0 - l_minor / l_major);
    arm.ray_angle_rad = RayAngle(axis, c_m, cells.nadir);
    arm.score = std::abs(1.0 - (arm.eccentricity + arm.area_m2 / o_.typical_arm_area_m2()) / 2.0);
    q.arm = static_cast<int>(arms.size());
    (*geo)[l] = {c, axis, std::sqrt(l_minor) * cell};
    arms.push_back(arm);
    any = true;
  }
  return any;
}

// Each blob's extent along its (final) line: linear in x along a run, so its end cells bound it.
void Segmenter::SetExtents(const std::vector<Geometry>& geo, std::vector<Moments>* m) {
  for (int i = 0; i < static_cast<int>(runs_.size()); ++i) {
    const int l = Root(runs_, i);
    Moments& q = (*m)[l];
    if (q.arm < 0) continue;
    const Run& r = runs_[i];
    const Geometry& g = geo[l];
    const double dy = (r.y - g.c.y()) * g.axis.y();
    const double s0 = (r.x0 - g.c.x()) * g.axis.x() + dy;
    const double s1 = (r.x1 - 1 - g.c.x()) * g.axis.x() + dy;
    q.near = std::min(q.near, std::min(s0, s1));
    q.far = std::max(q.far, std::max(s0, s1));
  }
}

// Splits every blob at least split_min_width_m wide that holds two arms side by side.
void Segmenter::SplitWideBlobs(const GroundTile& tile, const SeenCells& seen, const std::vector<Moments>& m,
                               const std::vector<Geometry>& own, std::vector<Arm>& arms) {
  const int n = static_cast<int>(runs_.size());
  // Each blob's runs, in one list (counting sort by blob).
  blob_start_.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) ++blob_start_[root_[i] + 1];
  for (int l = 0; l < n; ++l) blob_start_[l + 1] += blob_start_[l];
  blob_runs_.resize(n);
  std::vector<int>& fill = blob_fill_;
  fill.assign(blob_start_.begin(), blob_start_.end() - 1);
  for (int i = 0; i < n; ++i) blob_runs_[fill[root_[i]]++] = i;
  for (int l = 0; l < n; ++l) {
    if (m[l].arm >= 0 && arms[m[l].arm].width_m >= o_.split_min_width_m()) Split(tile, seen, l, m[l].arm, own[l], arms);
  }
}

// Two lines fitted to the blob's cells by alternating assignment and weighted PCA (k-lines),
// started either side of the whole blob's line.
void Segmenter::Split(const GroundTile& tile, const SeenCells& seen, int blob, int index, const Geometry& own,
                      std::vector<Arm>& arms) {
  const Eigen::Vector2d normal0(-own.axis.y(), own.axis.x());
  // Gate: a solid bar's halves give 0.50-0.53 of the whole's spread; nothing to split.
  const double ratio = HalvesSpreadRatio(blob, own.c, normal0);
  if (ratio < 0 || (ratio > o_.split_max_sigma_ratio() && ratio < kSolidBarHalvesMaxRatio)) return;
  GatherCells(blob);
  const CellGrid cells = CellsOf(tile, binning_);
  const double offset = own.sigma_minor_m / cells.cell;
  Eigen::Vector2d c[2] = {own.c + offset * normal0, own.c - offset * normal0}, axis[2] = {own.axis, own.axis};
  if (!TwoLines(own.axis, c, axis)) return;
  Arm part[2] = {arms[index], arms[index]};
  for (int k = 0; k < 2; ++k) {
    part[k].split_from = index;
    if (!PartArm(tile, seen, cells, k, c[k], axis[k], own.sigma_minor_m, &part[k])) return;
  }
  arms.push_back(part[0]);
  arms.push_back(part[1]);
}

// In closed form per run (cells counted, not weighted): the larger spread across the blob's own
// line (through c0, normal `normal0`) of its two halves, over the whole's; -1 when a half is empty.
double Segmenter::HalvesSpreadRatio(int blob, const Eigen::Vector2d& c0, const Eigen::Vector2d& normal0) const {
  double n[2] = {0, 0}, sx[2] = {0, 0}, sy[2] = {0, 0}, sxx[2] = {0, 0}, sxy[2] = {0, 0}, syy[2] = {0, 0};
  auto add = [&](int k, double y, double lo, double hi) {  // cells x in [lo, hi]
    if (hi < lo) return;
    const double m = hi - lo + 1, s1 = (lo + hi) * m / 2;
    const double s2 = (hi * (hi + 1) * (2 * hi + 1) - (lo - 1) * lo * (2 * lo - 1)) / 6;
    n[k] += m, sx[k] += s1, sy[k] += m * y, sxx[k] += s2, sxy[k] += s1 * y, syy[k] += m * y * y;
  };
  for (int i = blob_start_[blob]; i < blob_start_[blob + 1]; ++i) {
    const Run& r = runs_[blob_runs_[i]];
    const double x_lo = r.x0, x_hi = r.x1 - 1;
    // t(x) = normal0 . ((x, y) - c0): the cells on its positive side form one interval.
    const double t_at = normal0.y() * (r.y - c0.y()) - normal0.x() * c0.x();
    if (std::abs(normal0.x()) < 1e-12) {
      add(t_at >= 0 ? 0 : 1, r.y, x_lo, x_hi);
      continue;
    }
    const double x_cut = -t_at / normal0.x();
    const double below = std::min(x_hi, std::ceil(x_cut) - 1), above = std::max(x_lo, std::ceil(x_cut));
    add(normal0.x() > 0 ? 1 : 0, r.y, x_lo, below);
    add(normal0.x() > 0 ? 0 : 1, r.y, above, x_hi);
  }
  // The least variance of cells counted `m` with sums (sx, sy, sxx, sxy, syy).
  auto minor_variance = [](double m, double sx, double sy, double sxx, double sxy, double syy) {
    const Eigen::Vector2d c(sx / m, sy / m);
    Eigen::Matrix2d cov;
    cov << sxx / m - c.x() * c.x(), sxy / m - c.x() * c.y(), 0, syy / m - c.y() * c.y();
    cov(1, 0) = cov(0, 1);
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(0);
  };
  const double whole_var = std::max(minor_variance(n[0] + n[1], sx[0] + sx[1], sy[0] + sy[1], sxx[0] + sxx[1],
                                                   sxy[0] + sxy[1], syy[0] + syy[1]),
                                    1e-12);
  double ratio = 0;
  for (int k = 0; k < 2; ++k) {
    if (n[k] < 1) return -1;
    const double v = minor_variance(n[k], sx[k], sy[k], sxx[k], sxy[k], syy[k]);
    ratio = std::max(ratio, std::sqrt(std::max(v, 0.0) / whole_var));
  }
  return ratio;
}

// The blob's cells (x, y, level) into cells_.
void Segmenter::GatherCells(int blob) {
  cells_.clear();
  for (int i = blob_start_[blob]; i < blob_start_[blob + 1]; ++i) {
    const Run& r = runs_[blob_runs_[i]];
    const uint8_t* row = small_.ptr<uint8_t>(r.y);
    for (int x = r.x0; x < r.x1; ++x) cells_.emplace_back(x, r.y, row[x]);
  }
}

// k-lines on cells_ from lines (c[k], axis[k]), each cell to the nearer line (side_), each line
// refit by weighted PCA, up to 10 times; false when a line loses every cell.
bool Segmenter::TwoLines(const Eigen::Vector2d& axis0, Eigen::Vector2d c_io[2], Eigen::Vector2d axis_io[2]) {
  // Local copies: the stores to side (bytes, which may alias anything) would otherwise reload the
  // lines from memory for every cell.
  Eigen::Vector2d c[2] = {c_io[0], c_io[1]}, axis[2] = {axis_io[0], axis_io[1]};
  std::vector<uint8_t>& side = side_;
  side.assign(cells_.size(), 2);
  LineFit fit[2];
  for (int iteration = 0; iteration < 10; ++iteration) {
    bool changed = false;
    fit[0] = fit[1] = LineFit();
    for (size_t i = 0; i < cells_.size(); ++i) {
      const Eigen::Vector2d p = cells_[i].head<2>();
      const uint8_t k = std::abs(Cross(axis[0], p - c[0])) <= std::abs(Cross(axis[1], p - c[1])) ? 0 : 1;
      changed = changed || side[i] != k;
      side[i] = k;
      LineFit& f = fit[k];
      f.n += 1;
      f.w += cells_[i].z();
      f.c += cells_[i].z() * p;
    }
    if (!changed) break;
    if (fit[0].w <= 0 || fit[1].w <= 0) return false;
    for (LineFit& f : fit) f.c /= f.w;
    for (size_t i = 0; i < cells_.size(); ++i) {
      LineFit& f = fit[side[i]];
      const Eigen::Vector2d d = cells_[i].head<2>() - f.c;
      f.cov += cells_[i].z() * d * d.transpose();
    }
    for (int k = 0; k < 2; ++k) {
      fit[k].cov /= fit[k].w;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(fit[k].cov);
      c[k] = fit[k].c;
      axis[k] = eig.eigenvectors().col(1);
      if (axis[k].dot(axis0) < 0) axis[k] = -axis[k];
    }
  }
  for (int k = 0; k < 2; ++k) c_io[k] = c[k], axis_io[k] = axis[k];
  return true;
}

// The span [s_lo, s_hi] along line k (through c along axis) of its own cells: those contiguous
// along it from its centroid. The other arm's cells beyond this one's end may still be nearer to
// this line; they are not this arm's. False when the line has no cells.
bool Segmenter::OwnSpan(int k, const Eigen::Vector2d& c, const Eigen::Vector2d& axis, double* s_lo, double* s_hi) {
  // A cell is "between" two cells of its line when the gap along it is at most this (cells): a
  // diagonal step plus the bridged gap.
  const double max_step = 1.5 + gap_cells_;
  along_.clear();
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (side_[i] == k) along_.push_back((cells_[i].head<2>() - c).dot(axis));
  }
  if (along_.empty()) return false;
  std::sort(along_.begin(), along_.end());
  const size_t mid = std::lower_bound(along_.begin(), along_.end(), 0.0) - along_.begin();
  size_t lo = std::min(mid, along_.size() - 1), hi = lo;
  while (lo > 0 && along_[lo] - along_[lo - 1] <= max_step) --lo;
  while (hi + 1 < along_.size() && along_[hi + 1] - along_[hi] <= max_step) ++hi;
  *s_lo = along_[lo];
  *s_hi = along_[hi];
  return true;
}

// Line k's arm `a` (a copy of the whole blob's) from its own cells; false when they are too few
// or spread across more than split_max_sigma_ratio of the whole blob's `sigma_minor_m`.
bool Segmenter::PartArm(const GroundTile& tile, const SeenCells& seen, const CellGrid& cells, int k,
                        const Eigen::Vector2d& c, const Eigen::Vector2d& axis, double sigma_minor_m, Arm* a) {
  const double cell = cells.cell;
  double s_lo = 0, s_hi = 0;
  if (!OwnSpan(k, c, axis, &s_lo, &s_hi)) return false;
  auto own = [&](size_t i) {
    if (side_[i] != k) return false;
    const double s = (cells_[i].head<2>() - c).dot(axis);
    return s >= s_lo && s <= s_hi;
  };
  LineFit f;
  bool border = false;
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (!own(i)) continue;
    f.n += 1;
    f.w += cells_[i].z();
    f.c += cells_[i].z() * cells_[i].head<2>();
    const int x = static_cast<int>(cells_[i].x()), y = static_cast<int>(cells_[i].y());
    border = border || seen.Cut(y, x, x + 1);
  }
  if (f.n < o_.min_arm_area_m2() / (cell * cell) || f.w <= 0) return false;
  f.c /= f.w;
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (!own(i)) continue;
    const Eigen::Vector2d d = cells_[i].head<2>() - f.c;
    f.cov += cells_[i].z() * d * d.transpose();
  }
  f.cov /= f.w;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(f.cov);
  const double l_major = std::max(eig.eigenvalues()(1), 1e-12);
  const double l_minor = std::clamp(eig.eigenvalues()(0), 0.0, l_major);
  if (std::sqrt(l_minor) * cell > o_.split_max_sigma_ratio() * sigma_minor_m) return false;
  a->area_m2 = f.n * cell * cell;
  a->centroid_m = cells.origin + f.c * cell;
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  a->axis = major.dot(a->centroid_m - cells.nadir) < 0 ? Eigen::Vector2d(-major) : major;
  a->orientation_rad = std::atan2(a->axis.y(), a->axis.x());
  a->eccentricity = std::sqrt(1.0 - l_minor / l_major);
  a->ray_angle_rad = RayAngle(a->axis, a->centroid_m, cells.nadir);
  a->score = std::abs(1.0 - (a->eccentricity + a->area_m2 / o_.typical_arm_area_m2()) / 2.0);
  double near = 1e300, far = -1e300;
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (!own(i)) continue;
    const double s = (cells_[i].head<2>() - f.c).dot(a->axis);
    near = std::min(near, s);
    far = std::max(far, s);
  }
  a->near_m = (near - 0.5) * cell;
  a->far_m = (far + 0.5) * cell;
  DirectionWithPrior(cells.nadir, o_, 0, a);
  // Cut off only if this line's own cells reach the edge of sight (not its neighbour's).
  a->truncated = border;
  FinishArm(tile, o_, std::sqrt(l_minor) * cell, a);
  return true;
}

}  // namespace asparagus::fusion::internal
