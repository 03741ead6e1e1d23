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

// Every length in metres, areas m^2, angles radians (rig frame).
struct HypothesisOptions {
  // Segmentation works on tiles reduced by this factor (area averaging), for speed; moments use
  // the averaged grey levels, so lines keep sub-pixel accuracy. 1..4.
  int binning = 2;
  // Diameter of the closing element (0: no closing).
  double closing_m = 0.005;
  // Arm gates.
  double min_arm_area_m2 = 1.5e-4;
  double min_arm_length_m = 0.03;
  double min_arm_width_m = 0.004;
  double min_arm_solidity = 0.5;
  // With every camera in the instant, a pair of arms (no third line to confirm where they
  // cross) needs both this solid: against the simulator, weed tufts' blobs in pairs measured
  // 0.52-0.64 (one 0.73), spears' arms 0.66 and up. Not applied with a camera missing (pairs are
  // then the rule), nor to a merged blob inside a pair's crossing. 0.65 as deployed: at 640x480
  // farm clutter 9 -> 1 of 259 object-frames (fusion_node/README.md). 0: off.
  double min_pair_solidity = 0;
  // A blob less solid than low_solidity (two arms merged side by side or end to end, a leaf
  // against one) has a line less certain than its length says: its variance is multiplied by
  // (low_solidity / solidity)^low_solidity_exponent in the base point, its covariance and the
  // max_line_chi2 test. (A clean wedge-shaped arm: 0.87-0.97.) Off (0) as deployed:
  // fusion_node/README.md. A pair of oversized arms that both run out of sight (no apex to
  // check) skips the size priors S and t only if both are at least low_solidity solid; a pair
  // whose merged third line passes through its crossing, only if that blob is.
  double low_solidity = 0.9;
  double low_solidity_exponent = 0;
  double max_ray_angle_rad = 0.7;
  // Clumps: a blob at least this wide (mean width) is also tried as two lines side by side (two
  // spears' arms merged); the two are kept, beside the whole blob, when each line's spread across
  // itself is at most this share of the whole blob's (0.5 for a solid bar cut in two halves).
  // 0 width: never tried.
  double split_min_width_m = 0.014;
  double split_max_sigma_ratio = 0.45;
  // Arms merged end to end (a farther spear's, a leaf's, on about the same camera ray): a blob
  // whose whole line misses the centroid of its first `near_part_length_m` by more than
  // `near_part_max_offset_m` has its line refit to that part (Arm::end_merged). 0 length: off.
  double near_part_length_m = 0.05;
  double near_part_max_offset_m = 0.001;
  // Paper's constants: typical arm area mu_A and arm length mu_l, sigma_l (fusion_node/README.md
  // says how to estimate them from the simulator).
  double typical_arm_area_m2 = 3.4e-3;
  double arm_length_mean_m = 0.208;
  double arm_length_sigma_m = 0.106;
  // Acceptance: mean score S (paper 0.6), length t statistic (paper 1), over the own arms that
  // are not end-merged (Arm::end_merged: their size is also a farther object's) if any.
  double max_score = 0.6;
  double max_length_t = 3.0;
  // Geometry of a base on an arm: it lies between `base_before_near_m` before the arm's near end
  // (toward the nadir) and `base_after_near_m` after it, within `max_line_distance_m` of every
  // arm's line; two lines meet at no less than `min_crossing_angle_rad` (a triangle may have one
  // pair that does not: two cameras facing each other across the spear see its arms on one line).
  double base_before_near_m = 0.006;
  // The lowest part of a stem the map may not mark as spear (real and simulated spears are pale,
  // often purple, near the ground; soil may cover it): a camera at height z, d from the base, sees
  // it as up to h d / (z - h) more ground between the base and its arm's near end.
  double hidden_base_height_m = 0.03;
  double base_after_near_m = 0.02;
  // The arms' near ends agree on one base: it lies r - h d_i / (z_i - h) past arm i's near end,
  // for one r in [-base_before_near_m, base_after_near_m] (the stem's half-width and blur) and one
  // h in [0, hidden_base_height_m] (its unmarked foot), each within this. Two arms of different
  // spears in a clump crossing near both near ends do not (one reaches past the crossing, the
  // other stops short of it). 0: off.
  double max_near_end_misfit_m = 0;
  double max_line_distance_m = 0.004;
  double min_crossing_angle_rad = 0.2;
  // A triangle's lines meet: the sum of their squared distances from the base, each over its
  // line's variance (chi-square, one degree of freedom for three lines), is at most this.
  double max_line_chi2 = 9;
  // Line uncertainty: offset at the centroid and direction (of an arm of arm_length_mean_m; it
  // grows as length^-3/2), giving each line's perpendicular sigma at the base. The base is the
  // lines' weighted least-squares meeting point, its covariance theirs plus the paper's Steiner
  // circumellipse scaled by the mean score.
  double line_offset_sigma_m = 0.0005;
  double line_angle_sigma_rad = 0.004;
  // Upright prior: an upright spear's arm lies on the ray from its camera's nadir through the
  // base, up to the lean of the stem (this sigma). An arm whose direction agrees with that ray
  // within 3 sigma of both is turned toward it by their weights (a short arm's direction is
  // mostly the ray's, a long one keeps its own); others (leaning spears) keep theirs. 0: off.
  double upright_ray_sigma_rad = 0.02;
  // Acceptance: largest standard deviation of the base covariance (the paper's ||Sigma|| < 1 in
  // 1 mm pixels).
  double max_base_sigma_m = 0.006;
  // Lowest height of a hypothesis, unless the height is only a lower bound (every arm cut off by
  // the edge of sight): simulated weed tufts paired as 2-3 cm stubs (and, at 640x480, as 4.5 cm
  // triangles: deployed 0.05). 0: off.
  double min_height_m = 0;
  // Share of a stem's length at its top that the map does not mark (the head's bracts, often
  // purple): heights and stem lengths are the marked part's over (1 - this). 0 for exact maps;
  // fusion_calibrate estimates it for a map (fusion_node/README.md).
  double unmarked_tip_fraction = 0;
  // The head (bracts, often purple) and apex get a weaker map response than the stem: from the
  // thresholded arm's far end, the arm is followed along its line while the tile's level on it
  // stays at or above `tip_threshold_fraction` of the tile's working threshold (0: off), bridging gaps up to
  // `tip_max_gap_m`.
  double tip_threshold_fraction = 0;
  double tip_max_gap_m = 0.003;
  // A head marked more weakly still (the map run at a finer resolution than it was trained at:
  // lab 2048x1536 heads at 70-100 of 255, threshold 228): the arm is also followed at
  // `tip_head_threshold_fraction` (0: not), and that walk wins when it reaches at least
  // `tip_head_min_length_m` further (a head is centimetres long; a blur tail past the apex, which
  // a lower level would also follow, a few pixels).
  double tip_head_threshold_fraction = 0;
  double tip_head_min_length_m = 0.015;
  // Uncertainty of an arm's length, for the height variance (and, at its far end, of the ray to
  // the apex, for the stem length's).
  double arm_length_error_m = 0.003;
  // The lean one ray cannot see (stem_lean_sigma_rad in the config): with a single whole arm the
  // apex is taken straight above the base, with this much more stem length variance.
  double stem_lean_sigma_rad = 0.1;
  // The rays from the cameras through their arms' far ends meet at the apex within this; an arm
  // whose ray misses by more (merged with a farther spear's) is left out of the height.
  double max_apex_ray_distance_m = 0.006;
  // A spear with one arm of its own whose base lies on another camera's blob (a nearer object's arm
  // merged with its own there) and crosses no arm of that camera there: that camera's line is taken
  // from the blob's cells (sampled every pixel, on the ray and whole pixels either side of it) in a
  // window from 3 mm past the base to `window_length_m` along the camera's ray,
  // `window_half_width_m` either side (rounded down to whole pixels), when they cover at least
  // `window_min_coverage` of its length, spread across the ray no more than a solid bar
  // `window_max_width_ratio` times the arm's width does (the spear seen from another side, with a
  // neighbour's cells at the window's edge) and no more than cells filling the window's width do,
  // and run along it within `window_max_slope` (one bar along the ray, not a lying spear across it
  // nor two arms side by side). The window starts where the arm's line meets the blob within half
  // the arm's width of its near end (the base lies about a radius from it). The arm and that line
  // (Arm::window) make a pair that ranks below every other pair and faces the size priors S and t
  // whatever its size; the height is the arm's alone, held as loosely as a bound, and the pair is
  // dropped when the blob's cells along the ray, walked on from the window as an arm's tip is, end
  // in sight short of the length a spear of `window_min_height_ratio` of that height has there (the
  // arm ran on into a farther object's, undetected). Not for an arm merged end to end itself (its
  // far end is not its spear's: no height). 0 length: off.
  double window_length_m = 0;
  double window_half_width_m = 0.012;
  double window_min_coverage = 0.9;
  double window_max_width_ratio = 1.3;
  double window_max_slope = 0.1;
  double window_min_height_ratio = 0.5;
  // Produce FusionResult::fused_image.
  bool fused_image = false;

  // Empty when usable; otherwise every problem, one per line.
  std::string Problems() const;
};

// The options of a fusion_node config's `hypotheses` message; throws std::invalid_argument on
// cross-field problems (the loader has checked each field's range).
HypothesisOptions ToHypothesisOptions(const config::FusionHypotheses& config);

// How far the near ends of arms[set[0..k)] miss the one base `base`: the least, over the
// unmarked foot's height h in [0, hidden_base_height_m], of the largest distance of an arm's
// implied offset r (see max_near_end_misfit_m) from the one they share, with that shared r held
// to [-base_before_near_m, base_after_near_m].
double NearEndMisfit(const std::vector<Arm>& arms, const std::vector<int>& set, int k, const Eigen::Vector2d& base,
                     const HypothesisOptions& o);

class HypothesisFinder {
 public:
  // `region`: the common ground region, where bases are sought (tiles may reach beyond it, by
  // the rig's tile margin) and the fused image's grid. Throws std::invalid_argument on unusable
  // options.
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
