#include "fusion_node/hypotheses.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>


#include "common/config.h"
#include "fusion_node/internal/candidate.h"
#include "fusion_node/internal/crossings.h"
#include "fusion_node/internal/segment.h"
#include "fusion_node/internal/select.h"

namespace asparagus::fusion {

namespace {

// Throws naming a tile whose map does not match its grid or whose camera is not above ground.
void CheckTile(const GroundTile& t) {
  if (t.probability.type() != CV_8UC1 || t.probability.rows != t.grid.height_px ||
      t.probability.cols != t.grid.width_px || !(t.camera_position_rig.z() > 0)) {
    throw std::invalid_argument("HypothesisFinder::Find: tile of camera '" + t.camera_id +
                                "' is malformed (check it with TileSynchroniser first)");
  }
}

// The tiles' maps added (saturating) on the region's grid.
cv::Mat FuseImage(const Instant& instant, const GroundGrid& region) {
  cv::Mat fused = cv::Mat::zeros(region.height_px, region.width_px, CV_8UC1);
  for (const GroundTile& t : instant.tiles) {
    const Eigen::Vector2i at = region.NearestPixel(Eigen::Vector2d(t.grid.origin_x_m, t.grid.origin_y_m));
    const cv::Rect roi(at.x(), at.y(), t.grid.width_px, t.grid.height_px);
    const cv::Rect clipped = roi & cv::Rect(0, 0, region.width_px, region.height_px);
    if (clipped.area() == 0) continue;
    cv::Mat dst = fused(clipped);
    cv::add(dst, t.probability(cv::Rect(clipped.tl() - roi.tl(), clipped.size())), dst);
  }
  return fused;
}

}  // namespace

HypothesisOptions ToHypothesisOptions(const config::FusionHypotheses& config) {
  CheckConfigRules(config, "hypothesis options");
  return HypothesisOptions{config, false};
}

HypothesisFinder::HypothesisFinder(const HypothesisOptions& options, const GroundGrid& region)
    : options_(options), region_(region) {
  CheckConfigRules(options_.config, "hypothesis options");
  if (!(region_.resolution_m_per_px > 0) || region_.width_px <= 0 || region_.height_px <= 0) {
    throw std::invalid_argument("HypothesisFinder: empty region");
  }
  segmenter_ = std::make_unique<internal::Segmenter>(options_.config, region_.resolution_m_per_px);
}

HypothesisFinder::HypothesisFinder(HypothesisFinder&&) noexcept = default;
HypothesisFinder& HypothesisFinder::operator=(HypothesisFinder&&) noexcept = default;
HypothesisFinder::~HypothesisFinder() = default;

// A hypothesis has 2-3 arms (one per camera with more): a scan of the foot's height is cheap and
// needs no convexity.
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

// The stages: each tile segmented into arms (internal/segment.h); pairs of arms that can share a
// base, and window lines (internal/crossings.h); every set of arms judged as a candidate
// (internal/candidate.h); the best that share no arm chosen (internal/select.h).
FusionResult HypothesisFinder::Find(const Instant& instant) {
  FusionResult result;
  result.stamp_ns = instant.stamp_ns;
  result.missing_cameras = instant.missing_cameras;
  const config::FusionHypotheses& o = options_.config;
  const int num_tiles = static_cast<int>(instant.tiles.size());
  for (int i = 0; i < num_tiles; ++i) {
    CheckTile(instant.tiles[i]);
    segmenter_->Segment(instant.tiles[i], i, result.arms);
  }
  if (options_.fused_image) result.fused_image = FuseImage(instant, region_);
  internal::Crossings crossings = internal::FindCrossings(result.arms, num_tiles, o);
  if (o.window_length_m() > 0) internal::AddWindowLines(instant, o, &result.arms, &crossings);
  if (crossings.empty()) return result;
  const internal::Scene scene{instant, result.arms, o, segmenter_->seen(), std::sin(o.min_crossing_angle_rad()),
                              instant.degraded()};
  result.hypotheses = internal::SelectHypotheses(scene, region_, internal::ListCandidates(scene, crossings));
  return result;
}

}  // namespace asparagus::fusion
