// Paper section 3.2, procedure 3 (Hypothesis Generation), with the cameras kept apart.
//
// The paper sums the tiles and segments the sum, which merges the arms of different cameras
// wherever they cross (every base is such a crossing). Here each tile is segmented on its own, so
// every blob (arm) belongs to one camera, whose nadir it must point away from; a hypothesis takes
// at most one arm per camera, its base must sit at the near end of each of its arms, and each arm
// serves at most one accepted hypothesis (a blob split into two lines, a clump, serves up to two,
// one per line; a blob into which a farther spear's arm merged serves that spear's hypothesis as
// its merged line, and one more as its own arm). Triangles of three arms follow the paper's eq. 2
// and acceptance test, with the base at the lines' weighted least-squares meeting point rather
// than eq. 1's mean of corners;
// pairs of arms (a camera missing, or one arm merged in a clump) are accepted too, with the
// covariance of the two lines' intersection.
#pragma once

#include <opencv2/core/mat.hpp>

#include <map>
#include <string>
#include <vector>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion {

// What a HypothesisFinder works with.
struct HypothesisOptions {
  // Every option of hypothesis generation, each defined once with its unit, rule and default in
  // fusion_node_config.proto (FusionHypotheses); a field left unset takes its default.
  config::FusionHypotheses config;
  // Also make FusionResult::fused_image (fusion_node does when it publishes the ground image).
  bool fused_image = false;
};

// The options of a fusion_node config's `hypotheses` block. Throws std::invalid_argument naming
// every field that breaks its rule (as HypothesisFinder does).
HypothesisOptions ToHypothesisOptions(const config::FusionHypotheses& config);

// How far the near ends of arms[set[0..k)] miss the one base `base`: the least, over the
// unmarked foot's height h in [0, hidden_base_height_m], of the largest distance of an arm's
// implied offset r (see max_near_end_misfit_m) from the one they share, with that shared r held
// to [-base_before_near_m, base_after_near_m].
double NearEndMisfit(const std::vector<Arm>& arms, const std::vector<int>& set, int k, const Eigen::Vector2d& base,
                     const config::FusionHypotheses& o);

class HypothesisFinder {
 public:
  // `region`: the common ground region, where bases are sought (tiles may reach beyond it, by
  // the rig's tile margin) and the fused image's grid. Throws std::invalid_argument naming every
  // option that breaks its rule in fusion_node_config.proto.
  HypothesisFinder(const HypothesisOptions& options, const GroundGrid& region);

  // Finds the hypotheses of one instant. Tiles must have passed TileSynchroniser's checks (throws
  // std::invalid_argument otherwise). Not thread-safe (keeps work buffers).
  FusionResult Find(const Instant& instant);

  const HypothesisOptions& options() const { return options_; }

 private:
  // The reduced tile's cells (Segment's) that the camera sees whole; a blob that touches any
  // other cell, or the tile's border, is cut off by the edge of sight.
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

  void Segment(const GroundTile& tile, int camera, std::vector<Arm>& arms);
  // Appends the two lines of blob `blob` (its arm: arms[index]) if it holds two arms side by
  // side. `centroid` (reduced-tile cells), `axis` and `sigma_minor_m`: the blob's own line and
  // spread across it, before any refit or prior.
  void Split(const GroundTile& tile, const SeenCells& seen, int blob, int index, const Eigen::Vector2d& centroid,
             const Eigen::Vector2d& axis, double sigma_minor_m, std::vector<Arm>& arms);

  HypothesisOptions options_;
  GroundGrid region_;
  std::map<std::string, SeenCells> seen_;  // by camera id
  // A horizontal run [x0, x1) of spear cells of row y (gaps bridged), with its union-find parent.
  struct Run {
    int y, x0, x1;
    int parent;
  };
  cv::Mat small_;
  std::vector<Run> runs_;
  int gap_cells_ = 0;
  std::vector<int> row_start_;
  std::vector<int> root_;  // each run's blob
  std::vector<int> blob_start_, blob_runs_, blob_fill_;  // runs by blob (Split)
  std::vector<Eigen::Vector3d> cells_;  // Split's work buffers: x, y (cells), level
  std::vector<double> along_;
  std::vector<uint8_t> side_;
};

}  // namespace asparagus::fusion
