// One candidate hypothesis from a set of arms (HypothesisFinder's third stage), judged in named
// stages: the base where their lines meet, the arms measured at it, the size gates (paper's S and
// t), the base's covariance (eq. 2), the height from similar triangles and the apex from the
// rays, the window lines' reach, the stem length and the rank.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"
#include "fusion_node/internal/seen_cells.h"

namespace asparagus::fusion::internal {

// What every candidate of one instant is judged against.
struct Scene {
  const Instant& instant;
  const std::vector<Arm>& arms;
  const config::FusionHypotheses& o;
  // The cells each camera saw whole (by camera id): a window line's end in sight bounds it.
  const std::map<std::string, SeenCells>& seen;
  double min_sin = 0;  // of min_crossing_angle_rad
  bool degraded = false;  // a camera missing: pairs keep the arm gates only
};

// `arms` indexes Scene::arms; with `merged` the last is a blob this spear's arm merged into behind
// a nearer spear of the same camera ray: its line counts, its length (and score) do not.
struct ArmSet {
  std::vector<int> arms;
  bool merged = false;
  int own() const { return static_cast<int>(arms.size()) - (merged ? 1 : 0); }  // near end at the base
};

// Stage 1: where the own arms' lines meet.
struct BaseFit {
  std::vector<Eigen::Vector2d> corners;  // the crossings of pairs of own lines
  Eigen::Vector2d corner_mean = Eigen::Vector2d::Zero();  // paper eq. 1
  Eigen::Vector2d base = Eigen::Vector2d::Zero();  // the lines' weighted least-squares meeting point
  bool spread = false;  // k >= 3 lines not meeting within (k - 2) max_line_chi2 there
};
// False when too few pairs of lines cross (two need one corner, three two).
bool PlaceBase(const Scene& s, const ArmSet& set, BaseFit* fit);

// Stage 2: the arms measured at that base.
struct ArmsAtBase {
  std::vector<double> lengths;  // each arm's from the base to its far end, m
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();  // the own lines' information on the base
  double score = 0, rank_score = 0, mean_length = 0;  // over sized arms (score, length), own (rank)
  int sized = 0;  // own arms whose size is weighed
  bool on_blob = false;  // spear cells at the base or along the hidden foot (paper: "mean on a blob")
};
// False when the base cannot be some arm's (OnArm; InsideArm for a merged blob).
bool MeasureArms(const Scene& s, const ArmSet& set, const Eigen::Vector2d& base, ArmsAtBase* m);

// Stage 3: whether arms that meet so (three within their variances, two whose far-end rays meet
// or that are solid) and are each larger than typical skip the size priors S and t.
bool SkipsSizePriors(const Scene& s, const ArmSet& set, const BaseFit& fit, const ArmsAtBase& m);
// The near-end misfit, pair solidity, on-blob, S and t gates; `t`: the length's t statistic.
bool PassesGates(const Scene& s, const ArmSet& set, const BaseFit& fit, const ArmsAtBase& m, double* t);

// Stage 4: the base's covariance, the lines' with the Steiner ellipse of three corners (eq. 2).
Eigen::Matrix2d BaseCovariance(const BaseFit& fit, const ArmsAtBase& m);

// Stage 5: the height (similar triangles per camera, combined by inverse variance) and the apex
// (the far-end rays' meeting point, dropping the tallest until they agree).
struct Rays {
  std::vector<double> heights, weights;  // per arm counted
  std::vector<Eigen::Matrix3d> projections;  // onto the plane across each far-end ray
  std::vector<Eigen::Vector3d> cameras, directions;  // each far-end ray's camera and unit direction
  std::vector<int> keep;  // those that agree
  bool all_cut = true, any_clean = false;
  // Two of the kept rays meet at min_crossing_angle_rad or more, so they place the apex
  // (tip_rig); rays from one place (two cameras side by side) meet anywhere along their length.
  bool apex = false;
};
// Sets h->tip_rig (rays that place an apex), height_m, height_variance_m2,
// stem_length_is_lower_bound.
Rays MeasureHeight(const Scene& s, const ArmSet& set, const Eigen::Vector2d& base, const std::vector<double>& lengths,
                   Hypothesis* h);

// Stage 6: a window line's cells along its ray, ending in sight far short of the tip
// (window_min_height_ratio), say the arm ran on into a farther object's: false.
bool WindowLinesReachTip(const Scene& s, const ArmSet& set, const Eigen::Vector2d& base, double height_m);

// Stage 7: the stem's length and variance from the apex's covariance (two rays) or a lean along
// the one ray; `bound`: the height is only a bound. False below min_height_m (unless all cut).
bool MeasureStem(const Scene& s, const Rays& rays, const Eigen::Matrix2d& base_cov, bool bound, bool all_cut,
                 Hypothesis* h);

// A judged candidate: its hypothesis and rank (lower first).
struct Candidate {
  ArmSet set;
  Hypothesis h;
  double rank = 0;
  bool spread = false;  // BaseFit::spread
};

// Stage 8: more arms first (a merged arm counts half, a window line's pair below every other
// pair), then the tighter base, then the arms' S (capped at max_score).
double Rank(const config::FusionHypotheses& o, const ArmSet& set, bool spread, bool window, double max_var,
            double rank_score);

// Every stage in turn; false when a gate rejects the set.
bool Evaluate(const Scene& s, const ArmSet& set, Candidate* out);

}  // namespace asparagus::fusion::internal
