// Which cells of a reduced tile (Segmenter's) a camera sees whole: a blob touching any other
// cell, or the tile's border, is cut off by the edge of sight.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "fusion_node/fusion_types.h"

namespace asparagus::fusion::internal {

class SeenCells {
 public:
  // The cells of a tile of `grid` reduced by `binning`. Checks and recomputes only when the
  // footprint or the grid's size changed (a camera's is the same each instant until its
  // calibration changes); throws std::invalid_argument on a footprint that does not fit.
  void Set(const TileFootprint& footprint, const GroundGrid& grid, int binning);
  bool Seen(int x, int y) const {
    return x >= 0 && y >= 0 && x < sw_ && y < sh_ && (whole_.empty() || whole_[y * sw_ + x]);
  }
  // Cells x0..x1-1 of row y touch an unseen cell on their left (lower x), on their right, or
  // above or below.
  bool CutLeft(int y, int x0) const { return !Seen(x0 - 1, y) || !Seen(x0, y); }
  bool CutRight(int y, int x1) const { return !Seen(x1, y) || !Seen(x1 - 1, y); }
  bool CutAcross(int y, int x0, int x1) const;
  // The cell holding ground point `x` of a tile of `grid`, and its 8 neighbours, are seen.
  bool SeenAround(const GroundGrid& grid, const Eigen::Vector2d& x) const;
  bool Cut(int y, int x0, int x1) const { return CutLeft(y, x0) || CutRight(y, x1) || CutAcross(y, x0, x1); }

 private:
  TileFootprint footprint_;
  int width_px_ = 0, height_px_ = 0, binning_ = 0, sw_ = 0, sh_ = 0;
  std::vector<uint8_t> whole_;  // sw x sh, row-major, 1: seen whole; empty: every cell
  // Per row with whole_: its seen cells are [lo, hi) (a footprint's rows mostly are one span);
  // lo -1: they are not one interval.
  std::vector<int> row_lo_, row_hi_;
};

}  // namespace asparagus::fusion::internal
