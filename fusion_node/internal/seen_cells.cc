#include "fusion_node/internal/seen_cells.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace asparagus::fusion::internal {

void SeenCells::Set(const TileFootprint& f, const GroundGrid& grid, int b) {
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

bool SeenCells::SeenAround(const GroundGrid& grid, const Eigen::Vector2d& x) const {
  const Eigen::Vector2i px = grid.NearestPixel(x);
  const int cx = px.x() / binning_, cy = px.y() / binning_;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx)
      if (!Seen(cx + dx, cy + dy)) return false;
  return true;
}

bool SeenCells::CutAcross(int y, int x0, int x1) const {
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

}  // namespace asparagus::fusion::internal
