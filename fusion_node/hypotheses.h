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

#include <memory>
#include <vector>

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion {

namespace internal {
class Segmenter;
}  // namespace internal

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
  HypothesisFinder(HypothesisFinder&&) noexcept;
  HypothesisFinder& operator=(HypothesisFinder&&) noexcept;
  ~HypothesisFinder();

  // Finds the hypotheses of one instant. Tiles must have passed TileSynchroniser's checks (throws
  // std::invalid_argument otherwise). Not thread-safe (keeps work buffers).
  FusionResult Find(const Instant& instant);

  const HypothesisOptions& options() const { return options_; }

 private:
  HypothesisOptions options_;
  GroundGrid region_;
  std::unique_ptr<internal::Segmenter> segmenter_;  // keeps work buffers and each camera's seen cells
};

}  // namespace asparagus::fusion
