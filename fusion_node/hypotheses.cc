#include "fusion_node/hypotheses.h"

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/text_format.h>

#include "common/config.h"

namespace asparagus::fusion {

namespace {

// The loader's rules (fusion_node_config.proto) checked on options that may have been built in
// code: each field left unset takes its default, and the whole is checked as a file would be.
void CheckRules(const config::FusionHypotheses& config) {
  config::FusionHypotheses filled = config;
  const google::protobuf::Descriptor* d = filled.GetDescriptor();
  const google::protobuf::Reflection* r = filled.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const google::protobuf::FieldDescriptor* f = d->field(i);
    if (r->HasField(filled, f)) continue;
    if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE) {
      r->SetDouble(&filled, f, f->default_value_double());
    } else if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_UINT32) {
      r->SetUInt32(&filled, f, f->default_value_uint32());
    } else {
      throw std::logic_error("CheckRules: field " + f->name() + " is of a type it does not fill");
    }
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(filled, &text);
  try {
    ParseConfig<config::FusionHypotheses>(text, "hypothesis options");
  } catch (const ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
}

}  // namespace

HypothesisOptions ToHypothesisOptions(const config::FusionHypotheses& config) {
  CheckRules(config);
  return HypothesisOptions{config, false};
}

HypothesisFinder::HypothesisFinder(const HypothesisOptions& options, const GroundGrid& region)
    : options_(options), region_(region) {
  CheckRules(options_.config);
  if (!(region_.resolution_m_per_px > 0) || region_.width_px <= 0 || region_.height_px <= 0) {
    throw std::invalid_argument("HypothesisFinder: empty region");
  }
  // Gaps up to the closing diameter are bridged when linking runs (a closing's effect on
  // connectivity, without its cost).
  const config::FusionHypotheses& o = options_.config;
  gap_cells_ = static_cast<int>(std::floor(o.closing_diameter_m() / (region_.resolution_m_per_px * static_cast<int>(o.binning())) + 1e-9));
}

void HypothesisFinder::SeenCells::Set(const TileFootprint& f, const GroundGrid& grid, int b) {
  if (grid.width_px == width_px_ && grid.height_px == height_px_ && b == binning_ && f.spans == footprint_.spans) return;
  if (const std::string problem = f.Problem(grid); !problem.empty()) {
    throw std::invalid_argument("HypothesisFinder::Find: " + problem + " (check tiles with TileSynchroniser first)");
  }
  footprint_ = f;
  width_px_ = grid.width_px;
  height_px_ = grid.height_px;
  binning_ = b;
  const int sw = grid.width_px / b, sh = grid.height_px / b;
  sw_ = sw;
  sh_ = sh;
  whole_.clear();
  if (f.whole()) return;
  whole_.assign(static_cast<size_t>(sw) * sh, 0);
  row_lo_.assign(sh, 0);
  row_hi_.assign(sh, 0);
  std::vector<int> count;
  size_t i = 0;
  for (int y = 0; y < sh; ++y) {
    // Cell x is seen whole when each of its b pixel rows has a span over its b columns.
    count.assign(sw + 1, 0);
    while (i < f.spans.size() && f.spans[i].v < (y + 1) * b) {
      // Spans that touch in a row are one run of seen pixels.
      const int v = f.spans[i].v, begin = f.spans[i].begin;
      int end = f.spans[i].end;
      for (++i; i < f.spans.size() && f.spans[i].v == v && f.spans[i].begin == end; ++i) end = f.spans[i].end;
      const int x0 = (begin + b - 1) / b, x1 = std::min(sw, end / b);
      if (x0 >= x1) continue;
      ++count[x0];
      --count[x1];
    }
    int rows = 0, seen = 0, lo = sw, hi = 0;
    for (int x = 0; x < sw; ++x) {
      rows += count[x];
      const bool whole = rows == b;
      whole_[static_cast<size_t>(y) * sw + x] = whole;
      if (!whole) continue;
      ++seen;
      lo = std::min(lo, x);
      hi = x + 1;
    }
    if (seen == 0) lo = hi = 0;
    row_lo_[y] = seen == hi - lo ? lo : -1;
    row_hi_[y] = hi;
  }
}

bool HypothesisFinder::SeenCells::SeenAround(const GroundGrid& grid, const Eigen::Vector2d& x) const {
  const Eigen::Vector2i px = grid.NearestPixel(x);
  const int cx = px.x() / binning_, cy = px.y() / binning_;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (!Seen(cx + dx, cy + dy)) return false;
  return true;
}

bool HypothesisFinder::SeenCells::CutAcross(int y, int x0, int x1) const {
  if (y == 0 || y + 1 >= sh_) return true;
  if (whole_.empty()) return false;
  auto all_seen = [&](int row, int begin, int end) {
    if (row_lo_[row] >= 0) return row_lo_[row] <= begin && end <= row_hi_[row];
    for (int x = begin; x < end; ++x) {
      if (!whole_[static_cast<size_t>(row) * sw_ + x]) return false;
    }
    return true;
  };
  // Blobs are 8-connected: the cells diagonal to the run's ends count, and so do the run's own
  // (a run bridged across a gap between two spans of a row).
  const int begin = std::max(0, x0 - 1), end = std::min(sw_, x1 + 1);
  return !all_seen(y - 1, begin, end) || !all_seen(y + 1, begin, end) || !all_seen(y, x0, x1);
}

namespace {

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

// Angle between an arm's axis and the ray from its camera's nadir through its centroid.
double RayAngle(const Eigen::Vector2d& axis, const Eigen::Vector2d& centroid, const Eigen::Vector2d& nadir) {
  const Eigen::Vector2d ray = centroid - nadir;
  return ray.norm() > 1e-9 ? std::acos(std::clamp(axis.dot(ray.normalized()), -1.0, 1.0)) : M_PI;
}

// Sets the arm's direction variance (a line fitted to a bar of length L has one in proportion to
// 1 / L^3; line_angle_sigma_rad is that of a mean-length arm) and applies the upright prior.
// Call with the blob's own extents (before the tip walk).
void DirectionWithPrior(const Eigen::Vector2d& nadir, const config::FusionHypotheses& o, double fit_length_m, Arm* a) {
  const double length = std::max(fit_length_m > 0 ? fit_length_m : a->far_m - a->near_m, 0.1 * o.arm_length_mean_m());
  const double ratio = o.arm_length_mean_m() / length;
  const double fit = o.line_angle_sigma_rad() * o.line_angle_sigma_rad() * ratio * ratio * ratio;
  a->angle_variance_rad2 = fit;
  const Eigen::Vector2d ray = a->centroid_m - nadir;
  const double prior = o.upright_ray_sigma_rad() * o.upright_ray_sigma_rad();
  if (prior <= 0 || ray.norm() < 1e-9) return;
  const Eigen::Vector2d r = ray.normalized();
  const double delta = std::atan2(a->axis.x() * r.y() - a->axis.y() * r.x(), a->axis.dot(r));
  if (delta * delta > 9 * (fit + prior)) return;
  const double turn = delta * fit / (fit + prior);
  const double c = std::cos(turn), s = std::sin(turn);
  a->axis = Eigen::Vector2d(c * a->axis.x() - s * a->axis.y(), s * a->axis.x() + c * a->axis.y());
  a->orientation_rad = std::atan2(a->axis.y(), a->axis.x());
  a->ray_angle_rad = std::abs(delta - turn);
  a->angle_variance_rad2 = fit * prior / (fit + prior);
}

struct Geometry {
  Eigen::Vector2d c;  // centroid, cells
  Eigen::Vector2d axis;
  double sigma_minor_m;
  double fit_length = 0;  // cells along the line its fit saw; 0: the whole blob
};

template <class Run>
int Root(std::vector<Run>& runs, int i) {
  while (runs[i].parent != i) {
    runs[i].parent = runs[runs[i].parent].parent;
    i = runs[i].parent;
  }
  return i;
}

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Similar triangles: the height of an upright spear whose arm is `l` long, its base `d` from the
// nadir of a camera at height `z`.
double HeightFromArm(double l, double d, double z) { return l * z / (d + l); }

// Moves the arm's far end out along its line while the tile's level there stays at or above
// `threshold_fraction` of its working threshold: the head and apex are marked more weakly than the
// stem. Samples every pixel on the line and one pixel either side (the line is sub-pixel, the apex
// narrow), bridging gaps up to tip_max_gap_m; returns whether the walk ran into the tile's edge
// (the arm is then cut off).
bool FollowTip(const GroundTile& tile, const config::FusionHypotheses& o, double threshold_fraction, Arm* arm) {
  const double res = tile.grid.resolution_m_per_px;
  const cv::Mat& p = tile.probability;
  const Eigen::Vector2d normal(-arm->axis.y(), arm->axis.x());
  const int max_gap = static_cast<int>(std::lround(o.tip_max_gap_m() / res));
  bool outside = false;
  auto level = [&](const Eigen::Vector2d& x) {
    const Eigen::Vector2i px = tile.grid.NearestPixel(x);
    const int u = px.x(), v = px.y();
    if (u < 1 || v < 1 || u >= p.cols - 1 || v >= p.rows - 1) {
      outside = true;
      return 0;
    }
    return static_cast<int>(p.at<uint8_t>(v, u));
  };
  const double level_sum = 3 * threshold_fraction * tile.working_threshold;
  double last = arm->far_m;
  int gap = 0;
  for (double s = arm->far_m; gap <= max_gap; s += res) {
    const Eigen::Vector2d x = arm->centroid_m + s * arm->axis;
    const int sum = level(x) + level(x + res * normal) + level(x - res * normal);
    if (outside) break;
    if (sum >= level_sum) {
      last = s + 0.5 * res;
      gap = 0;
    } else {
      ++gap;
    }
  }
  arm->far_m = std::max(arm->far_m, last);
  return outside;
}

// An arm's extent and direction are set: walks its tip, then its width, solidity and the per-arm
// gates. The solidity is over the thresholded extent, where its area and `sigma_minor_m` (its
// spread across the line) come from, not the walked tip's; the width over the whole.
void FinishArm(const GroundTile& tile, const config::FusionHypotheses& o, double sigma_minor_m, Arm* arm) {
  const double blob_length = arm->far_m - arm->near_m;
  if (o.tip_threshold_fraction() > 0 && FollowTip(tile, o, o.tip_threshold_fraction(), arm)) arm->truncated = true;
  const double length = arm->far_m - arm->near_m;
  arm->width_m = arm->area_m2 / length;
  arm->solidity = arm->area_m2 / blob_length / (std::sqrt(12.0) * sigma_minor_m + 1e-12);
  arm->usable = length >= o.min_arm_length_m() && arm->width_m >= o.min_arm_width_m() &&
                arm->solidity >= o.min_arm_solidity() && arm->ray_angle_rad <= o.max_ray_angle_rad();
}

// Where cell (x, y) lies along the blob's line, from its centroid (cells).
double Along(const Geometry& g, double x, double y) { return (x - g.c.x()) * g.axis.x() + (y - g.c.y()) * g.axis.y(); }

// Refits the blob's line (and its arm's) to the cells of `q`, part of the blob; returns false,
// keeping the whole blob's, when that part is no longer than it is wide (no axis worth the name).
bool RefitLine(const Moments& q, const Eigen::Vector2d& origin, double cell, const Eigen::Vector2d& nadir,
               Geometry* g, Arm* arm) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q.Covariance());
  if (eig.eigenvalues()(1) < 4 * std::max(eig.eigenvalues()(0), 0.0)) return false;
  Eigen::Vector2d axis = eig.eigenvectors().col(1);
  if (axis.dot(g->axis) < 0) axis = -axis;
  g->c = q.Centroid();
  g->axis = axis;
  arm->centroid_m = origin + g->c * cell;
  arm->axis = axis;
  arm->orientation_rad = std::atan2(axis.y(), axis.x());
  arm->ray_angle_rad = RayAngle(axis, arm->centroid_m, nadir);
  return true;
}

// A blob cut off by the edge of sight ends in a slanted cut, which pulls its centroid sideways
// and turns its axis: refits each such blob's line to the part before the cut (where the bar is
// whole), so a spear near the region's edge keeps an unbiased arm. Cells are the reduced tile's;
// `seen` says which the camera sees; `root[i]` is run i's blob.
template <class Run, class Seen>
void RefitCutArms(const std::vector<Run>& runs, const std::vector<int>& root, const cv::Mat& small, const Seen& seen,
                  const Eigen::Vector2d& origin, double cell, const Eigen::Vector2d& nadir,
                  const std::vector<Moments>& m, std::vector<Geometry>* geo, std::vector<Arm>& arms) {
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
    RefitLine(q, origin, cell, nadir, &(*geo)[l], &arms[m[l].arm]);
  }
}

// Refits the line of a blob holding two arms end to end (HypothesisOptions::near_part_length_m)
// to its near part, the nearer arm's alone; a short fit, whose direction leans on the upright
// prior (Geometry::fit_length).
template <class Run>
void RefitMergedNearEnds(const std::vector<Run>& runs, const std::vector<int>& root, const cv::Mat& small,
                         const Eigen::Vector2d& origin, double cell, const Eigen::Vector2d& nadir,
                         const config::FusionHypotheses& o, const std::vector<Moments>& m, std::vector<Geometry>* geo,
                         std::vector<Arm>& arms) {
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
    if (!RefitLine(q, origin, cell, nadir, &g, &arm)) continue;
    g.fit_length = part;
    arm.end_merged = true;
  }
}

}  // namespace

void HypothesisFinder::Segment(const GroundTile& tile, int camera, std::vector<Arm>& arms) {
  const int b = static_cast<int>(options_.config.binning());
  const cv::Mat& p = tile.probability;
  SeenCells& seen = seen_[tile.camera_id];
  seen.Set(tile.footprint, tile.grid, b);
  const int sw = p.cols / b, sh = p.rows / b;
  if (sw < 1 || sh < 1) return;
  if (b > 1) {
    cv::resize(p(cv::Rect(0, 0, sw * b, sh * b)), small_, cv::Size(sw, sh), 0, 0, cv::INTER_AREA);
  } else {
    small_ = p;
  }
  // Runs of cells at or above the threshold; the tile is mostly empty, so look 16 cells at a time
  // for the next run's start.
  const uint8_t level = tile.working_threshold;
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
  if (runs_.empty()) return;
  // 8-connected (plus bridged gaps) union of runs with the rows above.
  for (int y = 1; y < sh; ++y) {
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

  // Cell (x, y) of the reduced tile has its centre at tile pixel b x + (b - 1) / 2.
  const double res = tile.grid.resolution_m_per_px;
  const double cell = res * b;
  const Eigen::Vector2d origin(tile.grid.origin_x_m + 0.5 * (b - 1) * res,
                               tile.grid.origin_y_m + 0.5 * (b - 1) * res);
  const Eigen::Vector2d nadir = tile.camera_position_rig.head<2>();
  const double min_cells = options_.config.min_arm_area_m2() / (cell * cell);
  std::vector<Geometry> geo(n);
  bool any = false;
  for (int l = 0; l < n; ++l) {
    Moments& q = m[l];
    if (runs_[l].parent != l || q.n < min_cells || q.w <= 0) continue;
    const Eigen::Vector2d c = q.Centroid();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q.Covariance());
    const double l_major = std::max(eig.eigenvalues()(1), 1e-12);
    const double l_minor = std::clamp(eig.eigenvalues()(0), 0.0, l_major);
    Eigen::Vector2d axis = eig.eigenvectors().col(1);
    const Eigen::Vector2d c_m = origin + c * cell;
    if (axis.dot(c_m - nadir) < 0) axis = -axis;
    Arm arm;
    arm.camera = camera;
    arm.camera_rig = tile.camera_position_rig;
    arm.area_m2 = q.n * cell * cell;
    arm.centroid_m = c_m;
    arm.axis = axis;
    arm.orientation_rad = std::atan2(axis.y(), axis.x());
    arm.eccentricity = std::sqrt(1.0 - l_minor / l_major);
    arm.ray_angle_rad = RayAngle(axis, c_m, nadir);
    arm.score = std::abs(1.0 - (arm.eccentricity + arm.area_m2 / options_.config.typical_arm_area_m2()) / 2.0);
    q.arm = static_cast<int>(arms.size());
    geo[l] = {c, axis, std::sqrt(l_minor) * cell};
    arms.push_back(arm);
    any = true;
  }
  if (!any) return;
  root_.resize(n);
  for (int i = 0; i < n; ++i) root_[i] = Root(runs_, i);
  const std::vector<Geometry> own = options_.config.split_min_width_m() > 0 ? geo : std::vector<Geometry>();
  RefitCutArms(runs_, root_, small_, seen, origin, cell, nadir, m, &geo, arms);
  if (options_.config.near_part_length_m() > 0)
    RefitMergedNearEnds(runs_, root_, small_, origin, cell, nadir, options_.config, m, &geo, arms);
  // Extents along the line: linear in x along a run, so its end cells bound it.
  for (int i = 0; i < n; ++i) {
    const int l = Root(runs_, i);
    Moments& q = m[l];
    if (q.arm < 0) continue;
    const Run& r = runs_[i];
    const Geometry& g = geo[l];
    const double dy = (r.y - g.c.y()) * g.axis.y();
    const double s0 = (r.x0 - g.c.x()) * g.axis.x() + dy;
    const double s1 = (r.x1 - 1 - g.c.x()) * g.axis.x() + dy;
    q.near = std::min(q.near, std::min(s0, s1));
    q.far = std::max(q.far, std::max(s0, s1));
  }
  for (int l = 0; l < n; ++l) {
    if (m[l].arm < 0) continue;
    Arm& arm = arms[m[l].arm];
    // The extremes are cell centres: the blob reaches half a cell further.
    arm.near_m = (m[l].near - 0.5) * cell;
    arm.far_m = (m[l].far + 0.5) * cell;
    DirectionWithPrior(nadir, options_.config, geo[l].fit_length * cell, &arm);
    arm.truncated = m[l].border;
    FinishArm(tile, options_.config, geo[l].sigma_minor_m, &arm);
  }
  if (options_.config.split_min_width_m() > 0) {
    // Each blob's runs, in one list (counting sort by blob).
    blob_start_.assign(n + 1, 0);
    for (int i = 0; i < n; ++i) ++blob_start_[root_[i] + 1];
    for (int l = 0; l < n; ++l) blob_start_[l + 1] += blob_start_[l];
    blob_runs_.resize(n);
    std::vector<int>& fill = blob_fill_;
    fill.assign(blob_start_.begin(), blob_start_.end() - 1);
    for (int i = 0; i < n; ++i) blob_runs_[fill[root_[i]]++] = i;
    for (int l = 0; l < n; ++l) {
      if (m[l].arm >= 0 && arms[m[l].arm].width_m >= options_.config.split_min_width_m()) {
        Split(tile, seen, l, m[l].arm, own[l].c, own[l].axis, own[l].sigma_minor_m, arms);
      }
    }
  }
}

// A solid bar cut along its own line gives halves spreading 0.50 of it; the wedge of a spear's
// arm and cell rounding give up to 0.53 (measured on the ray scene's and the simulator's arms).
constexpr double kSolidBarHalvesMaxRatio = 0.535;

// Two lines fitted to the blob's cells by alternating assignment and weighted PCA (k-lines),
// started either side of the whole blob's line.
void HypothesisFinder::Split(const GroundTile& tile, const SeenCells& seen, int blob, int index, const Eigen::Vector2d& c0,
                             const Eigen::Vector2d& axis0, double sigma_minor_m, std::vector<Arm>& arms) {
  const config::FusionHypotheses& o = options_.config;
  const int b = static_cast<int>(o.binning());
  const double res = tile.grid.resolution_m_per_px, cell = res * b;
  const Eigen::Vector2d origin(tile.grid.origin_x_m + 0.5 * (b - 1) * res, tile.grid.origin_y_m + 0.5 * (b - 1) * res);
  const Eigen::Vector2d nadir = tile.camera_position_rig.head<2>();
  const Arm& whole = arms[index];
  const Eigen::Vector2d normal0(-axis0.y(), axis0.x());
  // Gate, in closed form per run (cells counted, not weighted): the spread across the blob's own
  // line of its two halves. A solid bar's halves give 0.50-0.53 of the whole's; nothing to split.
  {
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
    double ratio = 0, whole_var;
    {
      const double m = n[0] + n[1];
      const Eigen::Vector2d c(( sx[0] + sx[1]) / m, (sy[0] + sy[1]) / m);
      Eigen::Matrix2d cov;
      cov << (sxx[0] + sxx[1]) / m - c.x() * c.x(), (sxy[0] + sxy[1]) / m - c.x() * c.y(), 0,
          (syy[0] + syy[1]) / m - c.y() * c.y();
      cov(1, 0) = cov(0, 1);
      whole_var = std::max(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(0), 1e-12);
    }
    for (int k = 0; k < 2; ++k) {
      if (n[k] < 1) return;
      const Eigen::Vector2d c(sx[k] / n[k], sy[k] / n[k]);
      Eigen::Matrix2d cov;
      cov << sxx[k] / n[k] - c.x() * c.x(), sxy[k] / n[k] - c.x() * c.y(), 0, syy[k] / n[k] - c.y() * c.y();
      cov(1, 0) = cov(0, 1);
      const double v = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(0);
      ratio = std::max(ratio, std::sqrt(std::max(v, 0.0) / whole_var));
    }
    if (ratio > o.split_max_sigma_ratio() && ratio < kSolidBarHalvesMaxRatio) return;
  }
  cells_.clear();
  for (int i = blob_start_[blob]; i < blob_start_[blob + 1]; ++i) {
    const Run& r = runs_[blob_runs_[i]];
    const uint8_t* row = small_.ptr<uint8_t>(r.y);
    for (int x = r.x0; x < r.x1; ++x) cells_.emplace_back(x, r.y, row[x]);
  }
  const double offset = sigma_minor_m / cell;
  Eigen::Vector2d c[2] = {c0 + offset * normal0, c0 - offset * normal0}, axis[2] = {axis0, axis0};
  std::vector<uint8_t>& side = side_;
  side.assign(cells_.size(), 2);
  struct Fit {
    double n = 0, w = 0;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  } fit[2];
  for (int iteration = 0; iteration < 10; ++iteration) {
    bool changed = false;
    fit[0] = fit[1] = Fit();
    for (size_t i = 0; i < cells_.size(); ++i) {
      const Eigen::Vector2d p = cells_[i].head<2>();
      const uint8_t k = std::abs(Cross(axis[0], p - c[0])) <= std::abs(Cross(axis[1], p - c[1])) ? 0 : 1;
      changed = changed || side[i] != k;
      side[i] = k;
      Fit& f = fit[k];
      f.n += 1;
      f.w += cells_[i].z();
      f.c += cells_[i].z() * p;
    }
    if (!changed) break;
    if (fit[0].w <= 0 || fit[1].w <= 0) return;
    for (Fit& f : fit) f.c /= f.w;
    for (size_t i = 0; i < cells_.size(); ++i) {
      Fit& f = fit[side[i]];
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
  const double min_cells = o.min_arm_area_m2() / (cell * cell);
  // A cell is "between" two cells of its line when the gap along it is at most this (cells): a
  // diagonal step plus the bridged gap.
  const double max_step = 1.5 + gap_cells_;
  Arm part[2];
  for (int k = 0; k < 2; ++k) {
    // The line's own cells: those contiguous along it from its centroid. The other arm's cells
    // beyond this one's end may still be nearer to this line; they are not this arm's.
    along_.clear();
    for (size_t i = 0; i < cells_.size(); ++i) {
      if (side[i] == k) along_.push_back((cells_[i].head<2>() - c[k]).dot(axis[k]));
    }
    if (along_.empty()) return;
    std::sort(along_.begin(), along_.end());
    const size_t mid = std::lower_bound(along_.begin(), along_.end(), 0.0) - along_.begin();
    size_t lo = std::min(mid, along_.size() - 1), hi = lo;
    while (lo > 0 && along_[lo] - along_[lo - 1] <= max_step) --lo;
    while (hi + 1 < along_.size() && along_[hi + 1] - along_[hi] <= max_step) ++hi;
    const double s_lo = along_[lo], s_hi = along_[hi];
    Fit f;
    bool border = false;
    for (size_t i = 0; i < cells_.size(); ++i) {
      if (side[i] != k) continue;
      const double s = (cells_[i].head<2>() - c[k]).dot(axis[k]);
      if (s < s_lo || s > s_hi) continue;
      f.n += 1;
      f.w += cells_[i].z();
      f.c += cells_[i].z() * cells_[i].head<2>();
      const int x = static_cast<int>(cells_[i].x()), y = static_cast<int>(cells_[i].y());
      border = border || seen.Cut(y, x, x + 1);
    }
    if (f.n < min_cells || f.w <= 0) return;
    f.c /= f.w;
    for (size_t i = 0; i < cells_.size(); ++i) {
      if (side[i] != k) continue;
      const Eigen::Vector2d d = cells_[i].head<2>() - f.c;
      const double s = (cells_[i].head<2>() - c[k]).dot(axis[k]);
      if (s >= s_lo && s <= s_hi) f.cov += cells_[i].z() * d * d.transpose();
    }
    f.cov /= f.w;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(f.cov);
    const double l_major = std::max(eig.eigenvalues()(1), 1e-12);
    const double l_minor = std::clamp(eig.eigenvalues()(0), 0.0, l_major);
    if (std::sqrt(l_minor) * cell > o.split_max_sigma_ratio() * sigma_minor_m) return;
    Arm& a = part[k];
    a = whole;
    a.split_from = index;
    a.area_m2 = f.n * cell * cell;
    a.centroid_m = origin + f.c * cell;
    const Eigen::Vector2d major = eig.eigenvectors().col(1);
    a.axis = major.dot(a.centroid_m - nadir) < 0 ? Eigen::Vector2d(-major) : major;
    a.orientation_rad = std::atan2(a.axis.y(), a.axis.x());
    a.eccentricity = std::sqrt(1.0 - l_minor / l_major);
    a.ray_angle_rad = RayAngle(a.axis, a.centroid_m, nadir);
    a.score = std::abs(1.0 - (a.eccentricity + a.area_m2 / o.typical_arm_area_m2()) / 2.0);
    double near = 1e300, far = -1e300;
    for (size_t i = 0; i < cells_.size(); ++i) {
      if (side[i] != k) continue;
      const double s_fit = (cells_[i].head<2>() - c[k]).dot(axis[k]);
      if (s_fit < s_lo || s_fit > s_hi) continue;
      const double s = (cells_[i].head<2>() - f.c).dot(a.axis);
      near = std::min(near, s);
      far = std::max(far, s);
    }
    a.near_m = (near - 0.5) * cell;
    a.far_m = (far + 0.5) * cell;
    DirectionWithPrior(nadir, o, 0, &a);
    // Cut off only if this line's own cells reach the edge of sight (not its neighbour's).
    a.truncated = border;
    FinishArm(tile, o, std::sqrt(l_minor) * cell, &a);
  }
  arms.push_back(part[0]);
  arms.push_back(part[1]);
}

namespace {

// How much ground the unmarked lowest part of a stem based at `x` hides before the arm's near end.
double HiddenBase(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double z = a.camera_rig.z(), h = std::min(o.hidden_base_height_m(), 0.5 * z);
  return h * (x - a.camera_rig.head<2>()).norm() / (z - h);
}

// Whether `x` can be the base of the spear whose arm this is: on its line, at its near end.
bool OnArm(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const Eigen::Vector2d d = x - a.centroid_m;
  const double s = d.dot(a.axis);
  return std::abs(Cross(a.axis, d)) <= o.max_line_distance_m() &&
         s >= a.near_m - o.base_before_near_m() - HiddenBase(a, x, o) && s <= a.near_m + o.base_after_near_m();
}

// Whether `x` can be the base of a spear whose arm merged into this blob behind a nearer spear
// on the same ray from the camera: on its line, anywhere along it. A blob refit to its near part
// (end_merged) has the nearer spear's line, which the farther base can lie beside (lab: 7.5 mm to over 1 cm):
// there, on the blob, within half its width of that line.
bool InsideArm(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const Eigen::Vector2d d = x - a.centroid_m;
  const double s = d.dot(a.axis);
  const double across = a.end_merged ? std::max(o.max_line_distance_m(), 0.5 * a.width_m) : o.max_line_distance_m();
  return std::abs(Cross(a.axis, d)) <= across && s >= a.near_m && s <= a.far_m;
}

// Whether the rays from two cameras through their arms' far ends meet, within `tolerance`, at
// one apex. An arm cut off by the edge of sight (truncated) ends short of its apex: the other's
// ray, seen from its camera, must then land on its line at or beyond the cut. Both cut: no apex
// shows, so no (Find judges such a pair by its arms' solidity instead).
bool FarRaysMeet(const Arm& a, const Arm& b, double tolerance) {
  const Arm* whole = &a;
  const Arm* other = &b;
  if (whole->truncated) std::swap(whole, other);
  if (whole->truncated) return false;
  auto ray = [](const Arm& x) {
    const Eigen::Vector2d f = x.centroid_m + x.far_m * x.axis;
    return Eigen::Vector3d(Eigen::Vector3d(f.x(), f.y(), 0) - x.camera_rig);
  };
  const Eigen::Vector3d dw = ray(*whole), dot = ray(*other);
  const Eigen::Vector3d& cw = whole->camera_rig;
  const Eigen::Vector3d& co = other->camera_rig;
  if (!other->truncated) {
    const Eigen::Vector3d n = dw.cross(dot);
    if (!(n.norm() > 1e-9 * dw.norm() * dot.norm())) return false;  // parallel: no one apex
    return std::abs((co - cw).dot(n)) <= tolerance * n.norm();
  }
  // Where the whole arm's ray crosses the plane of the cut arm's camera and line.
  const Eigen::Vector3d n = Eigen::Vector3d(other->axis.x(), other->axis.y(), 0).cross(dot);
  const double t = n.dot(co - cw) / n.dot(dw);
  if (!(t > 0 && t <= 1)) return false;
  const Eigen::Vector3d x = cw + t * dw;
  if (!(x.z() < co.z() - 1e-3)) return false;
  const Eigen::Vector3d ground = co + (x - co) * (co.z() / (co.z() - x.z()));
  return (ground.head<2>() - other->centroid_m).dot(other->axis) >= other->far_m - tolerance;
}

// Variance of the arm's line across itself at `x`: the offset at the centroid plus the
// direction's error (DirectionWithPrior) over the lever to `x`.
double LineVariance(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double s = (x - a.centroid_m).dot(a.axis);
  return o.line_offset_sigma_m() * o.line_offset_sigma_m() + s * s * a.angle_variance_rad2;
}

// The arm's line's squared distance from `x` in its own variance there (one degree of freedom).
double LineChi2(const Arm& a, const Eigen::Vector2d& x, const config::FusionHypotheses& o) {
  const double d = Cross(a.axis, x - a.centroid_m);
  return d * d / LineVariance(a, x, o);
}

// Whether two arms' lines cross at under the angle whose sine is `min_sin` (Intersect's test).
bool Parallel(const Arm& a, const Arm& b, double min_sin) { return std::abs(Cross(a.axis, b.axis)) < min_sin; }

bool Intersect(const Arm& a, const Arm& b, double min_sin, Eigen::Vector2d* x) {
  if (Parallel(a, b, min_sin)) return false;
  const double det = Cross(a.axis, b.axis);
  const double t = Cross(b.centroid_m - a.centroid_m, b.axis) / det;
  *x = a.centroid_m + t * a.axis;
  return true;
}

bool OnBlob(const GroundTile& tile, const Eigen::Vector2d& x, int threshold) {
  const Eigen::Vector2i px = tile.grid.NearestPixel(x);
  const int u = px.x(), v = px.y();
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      const int uu = u + du, vv = v + dv;
      if (uu < 0 || vv < 0 || uu >= tile.probability.cols || vv >= tile.probability.rows) continue;
      if (tile.probability.at<uint8_t>(vv, uu) >= threshold) return true;
    }
  }
  return false;
}

// Camera `tile`'s line through the base of `own` (another camera's arm), from the tile's spear
// cells in a window along the camera's ray past the base (HypothesisOptions::window_length_m);
// false when they do not make one bar along the ray. The base is where own's line meets that
// line: both are refined together, from the point of own's line on the blob nearest its near end.
bool WindowLine(const GroundTile& tile, int camera, const Arm& own, const config::FusionHypotheses& o, Arm* out) {
  const Eigen::Vector2d nadir = tile.camera_position_rig.head<2>();
  const double step = tile.grid.resolution_m_per_px;
  const double min_sin = std::sin(o.min_crossing_angle_rad());
  const int reach = static_cast<int>(std::lround(0.5 * own.width_m / step));
  Eigen::Vector2d x;
  int k = 0;
  for (; k <= 2 * reach; ++k) {  // 0, +1, -1, +2, -2, ... pixels along own's line
    const double s = own.near_m + (k % 2 ? 1 : -1) * ((k + 1) / 2) * step;
    x = own.centroid_m + s * own.axis;
    if (OnBlob(tile, x, tile.working_threshold)) break;
  }
  if (k > 2 * reach) return false;
  // Rows of the window (one per pixel along the ray) that may hold no spear cell.
  const int rows = static_cast<int>(std::floor((o.window_length_m() - 0.003) / step + 1e-9)) + 1;
  const int may_miss = rows - static_cast<int>(std::ceil(o.window_min_coverage() * rows - 1e-9));
  // A solid bar's as wide as the arm times the ratio, and at most the window's own (cells piled
  // at its edges are two bars).
  const double max_sigma =
      std::min(o.window_max_width_ratio() * own.width_m, 2 * o.window_half_width_m()) / std::sqrt(12.0);
  // Samples across the ray every pixel, out to the half width either side.
  const int half_samples = static_cast<int>(std::floor(o.window_half_width_m() / step + 1e-9));
  for (int iteration = 0; iteration < 3; ++iteration) {
    const Eigen::Vector2d ray = (x - nadir).normalized();
    const Eigen::Vector2d across(-ray.y(), ray.x());
    double w = 0, wt = 0, wtt = 0, ws = 0, wss = 0, wst = 0;
    int missed = 0;
    // In pixels: one step along the ray per row, one across per sample.
    const Eigen::Vector2d start = tile.grid.ToPixel(x);
    for (int row = 0; row < rows; ++row) {
      const double s = 0.003 + row * step;
      const Eigen::Vector2d on_ray = start + (s / step) * ray;
      bool any = false;
      for (int j = -half_samples; j <= half_samples; ++j) {
        const Eigen::Vector2d p = on_ray + j * across;
        const int u = RoundToPixel(p.x()), v = RoundToPixel(p.y());
        if (u < 0 || v < 0 || u >= tile.probability.cols || v >= tile.probability.rows) continue;
        const int level = tile.probability.at<uint8_t>(v, u);
        if (level < tile.working_threshold) continue;
        any = true;
        const double t = j * step;
        w += level, wt += level * t, wtt += level * t * t;
        ws += level * s, wss += level * s * s, wst += level * s * t;
      }
      if (!any && ++missed > may_miss) return false;  // the cells cannot cover enough of it
    }
    if (w <= 0) return false;
    const double mt = wt / w, ms = ws / w;
    const double vt = wtt / w - mt * mt, vs = wss / w - ms * ms, cst = wst / w - ms * mt;
    if (!(vs > 0) || std::sqrt(std::max(vt, 0.0)) > max_sigma || std::abs(cst / vs) > o.window_max_slope())
      return false;
    const Eigen::Vector2d centre = x + mt * across;
    const double det = Cross(own.axis, ray);
    if (std::abs(det) < min_sin) return false;
    x = own.centroid_m + Cross(centre - own.centroid_m, ray) / det * own.axis;
  }
  Arm& a = *out;
  a = Arm();
  a.camera = camera;
  a.camera_rig = tile.camera_position_rig;
  a.axis = (x - nadir).normalized();
  const double half = 0.5 * o.window_length_m();
  a.centroid_m = x + half * a.axis;
  a.orientation_rad = std::atan2(a.axis.y(), a.axis.x());
  a.near_m = -half;
  a.far_m = half;
  // Its size is the arm's own (S and t weigh the spear's arm: as an end-merged blob's, it is
  // left out of them beside that arm); solid as the window's gates found it.
  a.area_m2 = own.area_m2;
  a.eccentricity = own.eccentricity;
  a.score = own.score;
  a.width_m = own.width_m;
  a.solidity = 1;
  a.truncated = true;
  a.end_merged = true;
  a.window = true;
  // Along the ray (the upright prior's direction, and its uncertainty).
  a.angle_variance_rad2 = o.upright_ray_sigma_rad() * o.upright_ray_sigma_rad();
  return true;
}

// How far past the base a window line's cells run along its ray: the window (at least its whole
// length), then walked on as an arm's tip is (with that walk off, at the threshold); -1 when they
// run into the tile's border.
double WindowExtent(const GroundTile& tile, const config::FusionHypotheses& o, const Arm& line) {
  Arm walked = line;
  return FollowTip(tile, o, o.tip_threshold_fraction() > 0 ? o.tip_threshold_fraction() : 1, &walked) ? -1.0 : walked.far_m - walked.near_m;
}

struct Candidate {
  std::vector<int> arms;
  Hypothesis h;
  double rank = 0;
  bool merged = false;  // the last arm is a blob this spear's arm merged into (its line only)
};

}  // namespace

// A hypothesis has 2-3 arms: a scan of the foot's height is cheap and needs no convexity.
double NearEndMisfit(const std::vector<Arm>& arms, const std::vector<int>& set, int k, const Eigen::Vector2d& x,
                     const config::FusionHypotheses& o) {
  constexpr int kSteps = 30;  // 1 mm of foot height at the default 3 cm
  double best = 1e300;
  for (int j = 0; j <= kSteps; ++j) {
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i < k; ++i) {
      const Arm& a = arms[set[i]];
      const double z = a.camera_rig.z(), h = std::min(o.hidden_base_height_m(), 0.5 * z) * j / kSteps;
      // The offset r this arm implies: how far `x` lies past its near end, plus what the foot hides.
      const double r = (x - a.centroid_m).dot(a.axis) - a.near_m + h * (x - a.camera_rig.head<2>()).norm() / (z - h);
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    const double r = std::clamp(0.5 * (lo + hi), -o.base_before_near_m(), o.base_after_near_m());
    best = std::min(best, std::max(hi - r, r - lo));
  }
  return best;
}

FusionResult HypothesisFinder::Find(const Instant& instant) {
  FusionResult result;
  result.stamp_ns = instant.stamp_ns;
  result.missing_cameras = instant.missing_cameras;
  const config::FusionHypotheses& o = options_.config;
  const int num_tiles = static_cast<int>(instant.tiles.size());
  const bool degraded = instant.degraded();
  for (int i = 0; i < num_tiles; ++i) {
    const GroundTile& t = instant.tiles[i];
    if (t.probability.type() != CV_8UC1 || t.probability.rows != t.grid.height_px ||
        t.probability.cols != t.grid.width_px || !(t.camera_position_rig.z() > 0)) {
      throw std::invalid_argument("HypothesisFinder::Find: tile of camera '" + t.camera_id +
                                  "' is malformed (check it with TileSynchroniser first)");
    }
    Segment(t, i, result.arms);
  }
  if (options_.fused_image) {
    result.fused_image = cv::Mat::zeros(region_.height_px, region_.width_px, CV_8UC1);
    for (const GroundTile& t : instant.tiles) {
      const Eigen::Vector2i at = region_.NearestPixel(Eigen::Vector2d(t.grid.origin_x_m, t.grid.origin_y_m));
      const cv::Rect roi(at.x(), at.y(), t.grid.width_px, t.grid.height_px);
      const cv::Rect clipped = roi & cv::Rect(0, 0, region_.width_px, region_.height_px);
      if (clipped.area() == 0) continue;
      cv::Mat dst = result.fused_image(clipped);
      cv::add(dst, t.probability(cv::Rect(clipped.tl() - roi.tl(), clipped.size())), dst);
    }
  }

  const std::vector<Arm>& arms = result.arms;
  int na = static_cast<int>(arms.size());
  std::vector<std::vector<int>> by_camera(num_tiles);
  for (int a = 0; a < na; ++a) {
    if (arms[a].usable) by_camera[arms[a].camera].push_back(a);
  }
  // Pairwise crossings where both arms can have their base.
  const double min_sin = std::sin(o.min_crossing_angle_rad());
  std::vector<int> edge(static_cast<size_t>(na) * na, -1);
  std::vector<Eigen::Vector2d> crossing;
  for (int ci = 0; ci < num_tiles; ++ci) {
    for (int cj = ci + 1; cj < num_tiles; ++cj) {
      for (int a : by_camera[ci]) {
        for (int b : by_camera[cj]) {
          Eigen::Vector2d x;
          if (!Intersect(arms[a], arms[b], min_sin, &x)) continue;
          if (!OnArm(arms[a], x, o) || !OnArm(arms[b], x, o)) continue;
          edge[a * na + b] = edge[b * na + a] = static_cast<int>(crossing.size());
          crossing.push_back(x);
        }
      }
    }
  }
  // Window lines (HypothesisOptions::window_length_m), for an arm with no crossing at its base
  // with any arm of that camera: (own arm, window line) pairs.
  std::vector<std::pair<int, int>> windows;
  if (o.window_length_m() > 0) {
    const int blobs = na;
    for (int own = 0; own < blobs; ++own) {
      const Arm a = arms[own];  // a copy: the window lines pushed below may move result.arms
      if (!a.usable || a.split_from >= 0 || a.end_merged) continue;
      for (int j = 0; j < num_tiles; ++j) {
        if (j == a.camera ||
            std::any_of(by_camera[j].begin(), by_camera[j].end(), [&](int b) { return edge[own * blobs + b] >= 0; }))
          continue;
        Arm line;
        if (!WindowLine(instant.tiles[j], j, a, o, &line)) continue;
        windows.emplace_back(own, static_cast<int>(result.arms.size()));
        result.arms.push_back(line);
      }
    }
    if (!windows.empty()) {  // the crossings' table, for every arm
      const int all = static_cast<int>(arms.size());
      std::vector<int> wider(static_cast<size_t>(all) * all, -1);
      for (int a = 0; a < blobs; ++a)
        std::copy(edge.begin() + a * blobs, edge.begin() + (a + 1) * blobs, wider.begin() + a * all);
      edge.swap(wider);
      na = all;
    }
  }
  if (crossing.empty() && windows.empty()) return result;

  // `merged`: the last arm of `set` is a blob this spear's arm merged into behind a nearer spear
  // of the same camera ray; its line counts, its length (and score) do not.
  auto evaluate = [&](const std::vector<int>& set, bool merged, Candidate* out) -> bool {
    const int k = static_cast<int>(set.size());
    const int k_own = merged ? k - 1 : k;  // arms whose near end is the base
    // A triangle may have one pair of lines that do not cross (two cameras facing each other
    // across the spear see its arms on one line); the third crosses both.
    std::vector<Eigen::Vector2d> corners;
    for (int i = 0; i < k_own; ++i) {
      for (int j = i + 1; j < k_own; ++j) {
        Eigen::Vector2d x;
        if (Intersect(arms[set[i]], arms[set[j]], min_sin, &x)) corners.push_back(x);
      }
    }
    if (static_cast<int>(corners.size()) < (k_own == 3 ? 2 : 1)) return false;
    Eigen::Vector2d mu = Eigen::Vector2d::Zero();
    for (const auto& c : corners) mu += c;
    mu /= static_cast<double>(corners.size());  // eq. 1 for a triangle
    bool spread = false;
    const Eigen::Vector2d corner_mean = mu;
    // The base where the lines meet best, each weighted by its perpendicular variance there: a
    // short arm's direction is far less certain than a long one's, and eq. 1 weighs them alike.
    for (int iteration = 0; iteration < 2; ++iteration) {
      Eigen::Matrix2d a_sum = Eigen::Matrix2d::Zero();
      Eigen::Vector2d b_sum = Eigen::Vector2d::Zero();
      for (int i = 0; i < k_own; ++i) {
        const Arm& a = arms[set[i]];
        const Eigen::Vector2d normal(-a.axis.y(), a.axis.x());
        const Eigen::Matrix2d nn = normal * normal.transpose() / LineVariance(a, mu, o);
        a_sum += nn;
        b_sum += nn * a.centroid_m;
      }
      mu = a_sum.ldlt().solve(b_sum);
    }
    // Lines that do not meet within their variances (one arm merged with another spear's) pull
    // the base off: such a triangle ranks as a pair, so that the pair of its two good arms wins
    // when there is one; it stays a candidate, so its arms form no ghost elsewhere.
    if (k_own >= 3) {
      double chi2 = 0;
      for (int i = 0; i < k_own; ++i) chi2 += LineChi2(arms[set[i]], mu, o);
      spread = chi2 > o.max_line_chi2();
    }
    Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
    // S and t weigh the size of the spear's own arms. A blob refit to its near part (end_merged)
    // is the nearer spear's arm, but its area and length are also the farther object's: beside an
    // arm that is not end-merged, its size is not weighed (in S, t, the mean length that makes a
    // pair oversize, and the S that scales the Steiner ellipse). The rank's S term keeps every own
    // arm's, so such a pair does not outrank one without (lab seed 3's clump at 2048x1536 swapped
    // its pairs so). `oversize` still asks every own arm to be large: a merged blob is.
    int whole = 0;  // own arms not end-merged
    for (int i = 0; i < k_own; ++i) whole += !arms[set[i]].end_merged;
    const bool skip_merged_size = whole > 0;
    const int sized = skip_merged_size ? whole : k_own;
    double score = 0, rank_score = 0, mean_length = 0;
    bool on_blob = false;
    std::vector<double> lengths(k);
    for (int i = 0; i < k; ++i) {
      const Arm& a = arms[set[i]];
      if (i < k_own ? !OnArm(a, mu, o) : !InsideArm(a, mu, o)) return false;
      const double s = (mu - a.centroid_m).dot(a.axis);
      lengths[i] = a.far_m - s;
      // The paper's "mean on a blob": spear cells at the base, or (an unmarked stem foot) along
      // the arm's line within the hidden length after it.
      if (!on_blob) {
        const GroundTile& tile = instant.tiles[a.camera];
        const double step = tile.grid.resolution_m_per_px;
        const double reach = o.base_before_near_m() + HiddenBase(a, mu, o);
        for (double u = 0; u <= reach + 0.5 * step && !on_blob; u += step)
          on_blob = OnBlob(tile, mu + u * a.axis, tile.working_threshold);
      }
      // A merged blob's line is a compromise of two arms: it confirms the base, not places it.
      if (i >= k_own) continue;
      const Eigen::Vector2d normal(-a.axis.y(), a.axis.x());
      info += normal * normal.transpose() / LineVariance(a, mu, o);
      rank_score += a.score;
      if (skip_merged_size && a.end_merged) continue;
      score += a.score;
      mean_length += lengths[i];
    }
    score /= sized;
    rank_score /= k_own;
    mean_length /= sized;
    if (o.max_near_end_misfit_m() > 0 && k_own >= 2 && NearEndMisfit(arms, set, k_own, mu, o) > o.max_near_end_misfit_m())
      return false;
    // S and t are priors on a typical arm's size. Spears over ~30 cm fail them by being large
    // (arms 0.4-0.65 m): arms that meet (three lines within max_line_chi2, or two whose far-end
    // rays meet, below), each larger than typical, need neither; with whole arms near the
    // region's edge (tile_margin_m) a 27 cm spear's pair is already that large. Short arms (a
    // weed, a spear cut off at the edge of sight) still face both.
    bool oversize = !spread && mean_length > o.arm_length_mean_m();
    for (int i = 0; i < k_own && oversize; ++i) {
      const Arm& a = arms[set[i]];
      oversize = a.eccentricity + a.area_m2 / o.typical_arm_area_m2() > 2.0;
    }
    // Two lines always cross; two rays in space seldom meet. A pair skips the priors only when
    // the rays through its arms' far ends meet at one apex (two spears' arms merged in a clump
    // make large blobs too, whose rays miss), or, when both arms run out of sight so that no
    // apex shows, when both are solid (a merged blob is less solid than low_solidity): a tall
    // spear near the edge of sight. Or when its merged third line passes through the crossing
    // within its variance, as a triangle's lines meet, and that blob is solid: two arms end to
    // end on one ray, not side by side. A blob refit to its near part has the nearer spear's
    // line; that the crossing lies on the blob (InsideArm, above) is then what it confirms.
    if (oversize && k_own == 2 && merged) {
      const Arm& m = arms[set[2]];
      oversize = m.solidity >= o.low_solidity() && (m.end_merged || LineChi2(m, mu, o) <= o.max_line_chi2());
    } else if (oversize && k_own == 2) {
      const Arm& a = arms[set[0]];
      const Arm& b = arms[set[1]];
      // A window line has no far end of its own, so no ray checks the arm's: no exemption.
      oversize = a.window || b.window ? false
                 : a.truncated && b.truncated ? std::min(a.solidity, b.solidity) >= o.low_solidity()
                                              : FarRaysMeet(a, b, o.max_apex_ray_distance_m());
    }
    // Two lines always cross somewhere: with every camera there and no third line confirming
    // the crossing, both blobs must look like a spear's arm (weed tufts pass S; their blobs are
    // less solid). With a camera missing, pairs are the rule and keep the arm gates only.
    if (k == 2 && !degraded && std::min(arms[set[0]].solidity, arms[set[1]].solidity) < o.min_pair_solidity())
      return false;
    if (!on_blob || (score >= o.max_score() && !oversize)) return false;
    const double t = std::abs(mean_length - o.arm_length_mean_m()) / (o.arm_length_sigma_m() / std::sqrt(sized));
    if (t >= o.max_length_t() && !oversize) return false;
    Eigen::Matrix2d cov = info.inverse();
    if (corners.size() >= 3) {
      // Paper eq. 2 in SI units: the Steiner circumellipse (whose matrix is 2/3 of the corners'
      // scatter about the centroid, semi-axes squared as eigenvalues) scaled by the mean score.
      // (Two corners, two lines on one: no triangle, the lines' covariance alone.)
      Eigen::Matrix2d steiner = Eigen::Matrix2d::Zero();
      for (const auto& c : corners) steiner += (c - corner_mean) * (c - corner_mean).transpose();
      cov += score * (2.0 / 3.0) * steiner;
    }
    const double max_var = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues()(1);
    if (!(max_var < o.max_base_sigma_m() * o.max_base_sigma_m())) return false;

    Hypothesis& h = out->h;
    h.base_rig = mu;
    h.base_covariance_m2 = cov;
    h.score = score;
    h.length_t = t;
    // Similar triangles per camera, combined by inverse variance; the spread between cameras
    // inflates the variance when it exceeds what the length error explains (Birge ratio). Arms
    // cut off by the edge of sight only give a lower bound: they count only when all are cut.
    bool all_cut = true, any_clean = false;
    for (int i = 0; i < k_own; ++i) {
      all_cut = all_cut && arms[set[i]].truncated;
      any_clean = any_clean || (!arms[set[i]].truncated && !arms[set[i]].end_merged);
    }
    double sw = 0, swh = 0;
    std::vector<double> hs, ws;
    std::vector<Eigen::Matrix3d> projs;
    std::vector<Eigen::Vector3d> cams;
    for (int i = 0; i < k_own; ++i) {
      const Arm& a = arms[set[i]];
      if (a.truncated && !all_cut) continue;
      if (a.window) continue;  // a window line has no far end
      // A blob merged end to end reaches past this spear's apex (to the farther object's end).
      if (a.end_merged && any_clean) continue;
      const Eigen::Vector3d& cam = instant.tiles[a.camera].camera_position_rig;
      const double d = (mu - cam.head<2>()).norm();
      const double l = std::max(lengths[i], 0.0);
      const double z = cam.z();
      hs.push_back(HeightFromArm(l, d, z));
      const double dh = z * d / ((d + l) * (d + l)) * o.arm_length_error_m();
      ws.push_back(1.0 / (dh * dh));
      sw += ws.back();
      swh += ws.back() * hs.back();
      const Eigen::Vector2d far = a.centroid_m + a.far_m * a.axis;
      const Eigen::Vector3d dir = (Eigen::Vector3d(far.x(), far.y(), 0) - cam).normalized();
      projs.push_back(Eigen::Matrix3d::Identity() - dir * dir.transpose());
      cams.push_back(cam);
    }
    // An arm merged with a farther spear's on the same ray only gets longer, and its ray then
    // misses the apex the others meet at: drop the tallest estimate until the rays agree.
    std::vector<int> keep(hs.size());
    for (size_t i = 0; i < hs.size(); ++i) keep[i] = static_cast<int>(i);
    auto triangulate = [&]() {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      for (int i : keep) {
        A += projs[i];
        rhs += projs[i] * cams[i];
      }
      return Eigen::Vector3d(A.ldlt().solve(rhs));
    };
    while (keep.size() >= 2) {
      h.tip_rig = triangulate();
      double worst = 0;
      for (int i : keep) worst = std::max(worst, (projs[i] * (h.tip_rig - cams[i])).norm());
      if (worst <= o.max_apex_ray_distance_m()) break;
      keep.erase(std::max_element(keep.begin(), keep.end(), [&](int x, int y) { return hs[x] < hs[y]; }));
    }
    sw = swh = 0;
    for (int i : keep) {
      sw += ws[i];
      swh += ws[i] * hs[i];
    }
    h.height_m = swh / sw;
    double chi2 = 0;
    for (int i : keep) chi2 += ws[i] * (hs[i] - h.height_m) * (hs[i] - h.height_m);
    const int kh = static_cast<int>(keep.size());
    h.height_variance_m2 = (1.0 / sw) * std::max(1.0, kh > 1 ? chi2 / (kh - 1) : 1.0);
    // A lower bound only: flagged, and with a variance as large as the height itself.
    h.stem_length_is_lower_bound = all_cut;
    // Every whole arm merged end to end with a farther object's: each reaches past the apex, so
    // the height is at most an upper bound, held as loosely as a lower bound.
    // A window line's pair has one far end, the arm's, which no other ray checks (it may run on
    // into a farther object's): its height is held as loosely as a bound too.
    const bool window = std::any_of(set.begin(), set.end(), [&](int i) { return arms[i].window; });
    // The window line's cells along its ray run at least to the tip of the arm's spear (further
    // when merged there). Ending far short of it (window_min_height_ratio), in sight, they say
    // the arm ran on into a farther object's: the pair is dropped.
    for (int i : set) {
      const Arm& line = arms[i];
      if (!line.window || o.window_min_height_ratio() <= 0) continue;
      const GroundTile& tile = instant.tiles[line.camera];
      const double l = WindowExtent(tile, o, line);  // from the line's near end, the base
      const Eigen::Vector2d beyond =
          line.centroid_m + (line.near_m + l + 2 * tile.grid.resolution_m_per_px) * line.axis;
      if (l < 0 || !seen_.at(tile.camera_id).SeenAround(tile.grid, beyond)) continue;  // out of sight: no bound
      const double d = (mu - tile.camera_position_rig.head<2>()).norm(), z = tile.camera_position_rig.z();
      if (HeightFromArm(l, d, z) < o.window_min_height_ratio() * h.height_m) return false;
    }
    const bool bound = !any_clean || window;  // (every arm cut off is such a bound too)
    if (bound) h.height_variance_m2 = std::max(h.height_variance_m2, h.height_m * h.height_m);
    const Eigen::Vector3d base3(mu.x(), mu.y(), 0);
    double stem_variance = h.height_variance_m2;
    if (kh >= 2) {
      // The apex's covariance from its rays: a far end off by the length error moves its ray, at
      // the apex's height, by that error times (z - h) / z. Per-camera similar triangles disagree
      // on a leaning spear however well its rays meet, so their spread does not enter here.
      Eigen::Matrix3d ray_info = Eigen::Matrix3d::Zero();
      double chi2_rays = 0;
      for (int i : keep) {
        const double z = cams[i].z();
        const double s = o.arm_length_error_m() * std::max(0.1, (z - h.tip_rig.z()) / z);
        ray_info += projs[i] / (s * s);
        chi2_rays += (projs[i] * (h.tip_rig - cams[i])).squaredNorm() / (s * s);
      }
      const int dof = 2 * kh - 3;
      const Eigen::Matrix3d tip_cov = ray_info.inverse() * std::max(1.0, chi2_rays / dof);
      const Eigen::Vector3d stem = h.tip_rig - base3;
      const Eigen::Vector3d u = stem.norm() > 1e-6 ? Eigen::Vector3d(stem.normalized()) : Eigen::Vector3d::UnitZ();
      const double v = u.dot(tip_cov * u) + u.head<2>().dot(cov * u.head<2>());
      // Rays too close to parallel to place the apex: the similar triangles' variance stands.
      if (std::isfinite(v) && v > 0) stem_variance = v;
    } else {
      // One ray: the apex straight above the base, at the similar-triangles height; a lean
      // along the ray, which it cannot see, changes that height by about h lean (z - h) / d.
      h.tip_rig = Eigen::Vector3d(mu.x(), mu.y(), h.height_m);
      const Eigen::Vector3d& cam = cams[keep[0]];  // the camera the height came from
      const double d = std::max((mu - cam.head<2>()).norm(), 0.05);
      const double lean = h.height_m * o.stem_lean_sigma_rad() * std::max(0.0, cam.z() - h.height_m) / d;
      stem_variance += lean * lean;
    }
    h.stem_length_m = (h.tip_rig - base3).norm();
    if (!all_cut && h.height_m < o.min_height_m()) return false;
    h.stem_length_variance_m2 = stem_variance;
    if (bound) h.stem_length_variance_m2 = std::max(h.stem_length_variance_m2, h.stem_length_m * h.stem_length_m);
    h.arms = set;
    for (int i = 0; i < k; ++i) h.camera_ids.push_back(instant.tiles[arms[set[i]].camera].camera_id);
    out->arms = set;
    out->merged = merged;
    // More arms first (a merged arm counts half, a window line's pair below every other pair),
    // then the tighter base. S over max_score only says the arms are large, which `oversize`
    // accepted: uncapped, a blob's halves (smaller, so smaller S) outranked its whole by more than
    // their looser base cost.
    out->rank = -1000.0 * (k_own - (spread ? 1.5 : 0.0) + (merged ? 0.5 : 0.0) - (window ? 0.7 : 0.0)) +
                std::sqrt(max_var) / o.max_base_sigma_m() +
                std::min(rank_score, o.max_score());
    return true;
  };

  std::vector<Candidate> candidates;
  // Triangles (paper), one arm per camera.
  for (int ci = 0; ci < num_tiles; ++ci) {
    for (int cj = ci + 1; cj < num_tiles; ++cj) {
      for (int ck = cj + 1; ck < num_tiles; ++ck) {
        for (int a : by_camera[ci]) {
          for (int b : by_camera[cj]) {
            const bool ab = edge[a * na + b] >= 0;
            if (!ab && !Parallel(arms[a], arms[b], min_sin)) continue;
            for (int c : by_camera[ck]) {
              // Crossings where each arm can have its base; one pair may be two arms on one line
              // instead (cameras facing each other across the spear), which evaluate places by
              // the third.
              const bool ac = edge[a * na + c] >= 0, bc = edge[b * na + c] >= 0;
              if (ab + ac + bc < 2 || (!ac && !Parallel(arms[a], arms[c], min_sin)) ||
                  (!bc && !Parallel(arms[b], arms[c], min_sin)))
                continue;
              Candidate cand;
              if (evaluate({a, b, c}, false, &cand)) candidates.push_back(std::move(cand));
            }
          }
        }
      }
    }
  }
  // Pairs: a camera missing, or an arm lost or merged in a clump; with a third camera's blob
  // into which this spear's arm merged when one is on the pair's crossing.
  for (int a = 0; a < na; ++a) {
    for (int b = a + 1; b < na; ++b) {
      const int e = edge[a * na + b];
      if (e < 0) continue;
      Candidate cand;
      if (evaluate({a, b}, false, &cand)) candidates.push_back(std::move(cand));
      for (int c = 0; c < na; ++c) {
        if (arms[c].camera == arms[a].camera || arms[c].camera == arms[b].camera) continue;
        if (!arms[c].usable || edge[a * na + c] >= 0 || edge[b * na + c] >= 0) continue;
        if (!InsideArm(arms[c], crossing[e], o)) continue;
        Candidate merged;
        if (evaluate({a, b, c}, true, &merged)) candidates.push_back(std::move(merged));
      }
    }
  }
  for (const auto& [own, line] : windows) {
    Candidate cand;
    if (evaluate({own, line}, false, &cand)) candidates.push_back(std::move(cand));
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) { return x.rank < y.rank; });
  // A split blob's two lines exclude the whole blob's line, not each other.
  std::vector<bool> used(na, false);
  std::vector<std::vector<int>> parts(na);
  for (int a = 0; a < na; ++a) {
    if (arms[a].split_from >= 0) parts[arms[a].split_from].push_back(a);
  }
  // A blob into which a farther spear's arm merged serves that spear as its merged line and,
  // once more, the spear at its own near end.
  std::vector<bool> used_merged(na, false);
  for (Candidate& c : candidates) {
    const int k_own = static_cast<int>(c.arms.size()) - (c.merged ? 1 : 0);
    if (std::any_of(c.arms.begin(), c.arms.begin() + k_own, [&](int a) { return used[a]; })) continue;
    if (c.merged && used_merged[c.arms.back()]) continue;
    if (c.merged) used_merged[c.arms.back()] = true;
    for (int i = 0; i < k_own; ++i) {
      const int a = c.arms[i];
      used[a] = true;
      if (arms[a].split_from >= 0) used[arms[a].split_from] = true;
      for (int part : parts[a]) used[part] = true;
    }
    // A spear standing in the tiles' margin beyond the region keeps its arms from serving
    // another hypothesis; it is not reported, as spears are sought inside the region.
    if (!region_.Contains(c.h.base_rig)) continue;
    result.hypotheses.push_back(std::move(c.h));
  }
  return result;
}

}  // namespace asparagus::fusion
